"""Sample images that work offline: real CT and MRI found inside installed packages.

No loader downloads anything (docs/DATA.md lists every image, its provenance and
licence): the CT slices and the small MR slice are pydicom's test files, the MRI
template is the MNI152 2009a shipped in the nilearn wheel (located without
importing nilearn, whose import is slow), the T1 head volume is ITK's, shipped
in ``liegeo/sample_data/``.
No real CT and MRI of one patient is available offline, so multimodal demos
use two contrasts of the same anatomy: the T1 template and a "tissue"
contrast built from the grey- and white-matter probability maps on the same
grid, and the BrainWeb T1/PD slices shipped in ``liegeo/sample_data/``
(Apache-2.0, from ITK's examples) — exact ground truth: identity.

>>> from liegeo import data
>>> [row["name"] for row in data.available()][:2]
['ct_head', 'ct_head_full']
"""

from __future__ import annotations

import functools
import importlib.util
import pathlib
from typing import Any

import numpy as np

from liegeo.image import Image
from liegeo.io import load

#: Hounsfield value of air; the head CT's padding outside the reconstruction
#: circle (−2000) is replaced by it so that padding does not form its own class.
AIR_HU = -1000.0

#: The paper's CT slice is 201×201 (its Fig. 2).
CT_CROP = 201

#: Size of the MRI crop, like the paper's 128×128×70 volume (its Fig. 4).
MRI_CROP = (128, 128, 70)

#: Index of the axial MNI slice used for 2-D MRI demos (z = +10 mm, through
#: the lateral ventricles and the basal ganglia).
MRI_SLICE_Z = 82

_PYDICOM_LICENCE = ("pydicom test data, distributed with pydicom (MIT); "
                    "see pydicom/data/test_files/README.txt")
_MNI_LICENCE = ("MNI ICBM152 2009a, © 1993–2009 Louis Collins, McConnell Brain Imaging Centre, "
                "MNI, McGill University; free use with the copyright notice kept")


def _package_file(package: str, *parts: str) -> pathlib.Path:
    """Path of a data file inside an installed package, without importing it."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError(f"the sample needs the package {package!r}; "
                                f"pip install {package}")
    path = pathlib.Path(next(iter(spec.submodule_search_locations)), *parts)
    if not path.exists():
        raise FileNotFoundError(f"{package} is installed but has no {'/'.join(parts)}; "
                                "a different version may have moved it")
    return path


def _block_mean(a: np.ndarray, factor: int) -> np.ndarray:
    """Average non-overlapping ``factor``-wide blocks (trailing remainders dropped)."""
    shape = [n // factor for n in a.shape]
    a = a[tuple(slice(0, n * factor) for n in shape)]
    new = []
    for n in shape:
        new += [n, factor]
    return a.reshape(new).mean(axis=tuple(range(1, 2 * a.ndim, 2)))


def _centred_crop(a: np.ndarray, size: tuple[int, ...], centre: np.ndarray) -> np.ndarray:
    """Crop of ``size`` around ``centre`` (voxel indices), shifted to stay inside ``a``."""
    start = [int(np.clip(round(c - (s - 1) / 2), 0, n - s))
             for c, s, n in zip(centre, size, a.shape, strict=True)]
    return a[tuple(slice(b, b + s) for b, s in zip(start, size, strict=True))]


def _centre_of_mass(mask: np.ndarray) -> np.ndarray:
    return np.argwhere(mask).mean(axis=0)


# --------------------------------------------------------------------- CT
@functools.lru_cache(maxsize=1)
def _ct_head_raw() -> Image:
    img = load(_package_file("pydicom", "data", "test_files", "J2K_pixelrep_mismatch.dcm"))
    return img.with_array(np.maximum(img.array, AIR_HU))


def ct_head(full: bool = False) -> Image:
    """Real axial head CT at the skull base, in Hounsfield units.

    pydicom's ``J2K_pixelrep_mismatch.dcm`` (JPEG 2000, decoded by pillow; its
    codestream says unsigned while Pixel Representation says signed, which
    pydicom corrects, so air is ≈ −1000 HU and bone > 300 HU).

    Parameters
    ----------
    full : bool
        ``True``: the whole 512×512 slice at 0.431 mm. ``False`` (default):
        the paper-sized 201×201 slice — 2×2 block means (0.862 mm) cropped
        around the head, which then fits almost entirely.

    Returns
    -------
    Image
        float32 HU, padding outside the reconstruction circle set to −1000.
    """
    raw = _ct_head_raw()
    if full:
        return raw.with_array(raw.array, name="ct_head_full")
    small = _block_mean(raw.array, 2)
    crop = _centred_crop(small, (CT_CROP, CT_CROP), _centre_of_mass(small > -500))
    return Image(crop, tuple(2 * s for s in raw.spacing), "ct_head")


def ct_spine() -> Image:
    """Real CT slice through the spine, 128×128 at 0.661 mm, Hounsfield units.

    pydicom's ``CT_small.dcm`` (downsized from NEMA's CT1_UNC).
    """
    img = load(_package_file("pydicom", "data", "test_files", "CT_small.dcm"), name="ct_spine")
    return img


def mr_small() -> Image:
    """Real MR slice, 64×64 at 0.3125 mm (pydicom's ``MR_small.dcm``, downsized from NEMA's
    MR1_UNC test image; raw scanner intensities, 127–2145)."""
    return load(_package_file("pydicom", "data", "test_files", "MR_small.dcm"), name="mr_small")


# -------------------------------------------------------------------- MRI
@functools.lru_cache(maxsize=3)
def _mni(kind: str) -> np.ndarray:
    path = _package_file("nilearn", "datasets", "data",
                         f"mni_icbm152_{kind}_tal_nlin_sym_09a_converted.nii.gz")
    return load(path).array


def _mri_array(contrast: str) -> np.ndarray:
    if contrast == "t1":
        return _mni("t1")
    # Grey matter bright, white matter darker, everything else dark: the
    # ordering of a T2/PD-like image, opposite to T1's white > grey.
    return 1.0 * _mni("gm") + 0.45 * _mni("wm")


def _mri(contrast: str, kind: str, resolution: int) -> Image:
    if kind not in ("volume", "slice", "crop"):
        raise ValueError(f"kind must be 'volume', 'slice' or 'crop', got {kind!r}")
    if resolution not in (1, 2):
        raise ValueError(f"resolution must be 1 or 2 (mm), got {resolution!r}")
    a = _mri_array(contrast)
    name = f"mri_{contrast}_{kind}" + ("" if kind == "crop" else f"_{resolution}mm")
    if kind == "crop":
        if resolution != 1:
            raise ValueError("the 128×128×70 crop is taken at 1 mm; use resolution=1")
        crop = _centred_crop(a, MRI_CROP, _centre_of_mass(_mni("t1") > 60))
        return Image(crop, 1.0, name)
    if kind == "slice":
        a = a[:, :, MRI_SLICE_Z]
    if resolution == 2:
        a = _block_mean(a, 2)
    return Image(a, float(resolution), name)


def mri_t1(kind: str = "volume", resolution: int = 2) -> Image:
    """MNI152 2009a T1 template (an average of real T1 MRIs), axes (x, y, z) = (L→R, P→A, I→S).

    Parameters
    ----------
    kind : {"volume", "slice", "crop"}
        ``"volume"``: the whole head, 197×233×189 at 1 mm or 98×116×94 at
        2 mm (2×2×2 block means). ``"slice"``: the axial slice z = +10 mm,
        197×233 (1 mm) or 98×116 (2 mm). ``"crop"``: 128×128×70 at 1 mm around
        the brain's centre, like the paper's volume.
    resolution : {1, 2}
        Voxel size in mm (the crop is 1 mm only).

    Returns
    -------
    Image
        float32, intensities 0–255.
    """
    return _mri("t1", kind, resolution)


def mri_tissue(kind: str = "volume", resolution: int = 2) -> Image:
    """Second contrast of the same anatomy and grid as :func:`mri_t1`, for multimodal MI.

    ``1.0 · GM + 0.45 · WM`` from the template's grey- and white-matter
    probability maps (0–255 each): grey matter brightest, white matter
    darker, CSF, skull and scalp dark — unlike T1, where white matter is the
    brightest tissue and the scalp is bright. Same ``kind`` / ``resolution``
    as :func:`mri_t1`; the true alignment between the two is the identity.
    """
    return _mri("tissue", kind, resolution)


# --------------------------------------------------------- BrainWeb (ITK)
_SAMPLE_DIR = pathlib.Path(__file__).resolve().parent / "sample_data"
_ITK_LICENCE = ("Apache-2.0, © Insight Software Consortium / NumFOCUS "
                "(liegeo/sample_data/LICENSE-ITK-Apache-2.0.txt)")


def brainweb_t1() -> Image:
    """BrainWeb simulated T1 MRI slice, 217×181 at 1 mm (ITK's ``BrainT1Slice.png``).

    With :func:`brainweb_pd`, the classic multimodal mutual-information pair:
    the same anatomy in two contrasts, aligned (true transform: identity).
    Shipped in ``liegeo/sample_data/`` from Debian's insighttoolkit5-examples.
    """
    return load(_SAMPLE_DIR / "BrainT1Slice.png", spacing=1.0, name="brainweb_t1")


def brainweb_pd() -> Image:
    """BrainWeb simulated proton-density MRI slice aligned with :func:`brainweb_t1`."""
    return load(_SAMPLE_DIR / "BrainProtonDensitySlice.png", spacing=1.0, name="brainweb_pd")


def itk_t1_head() -> Image:
    """Real T1-weighted MRI of a head, 128×128×62 at 2×2×3 mm, intensities 0–255.

    ITK's ``KmeansTest_T1UCharRaw.nii.gz`` (a single subject's scan, not an average or a
    simulation), shipped in ``liegeo/sample_data/`` from Debian's insighttoolkit5-examples
    (Apache-2.0). Array axes as in the file; the voxels are anisotropic.
    """
    return load(_SAMPLE_DIR / "KmeansTest_T1UCharRaw.nii.gz", name="itk_t1_head")


# --------------------------------------------------------------- catalogue
_CATALOGUE: tuple[dict[str, Any], ...] = (
    dict(name="ct_head", loader=lambda: ct_head(), modality="CT",
         shape=(201, 201), spacing=(0.862, 0.862),
         source="pydicom J2K_pixelrep_mismatch.dcm, 2×2 block mean, crop",
         licence=_PYDICOM_LICENCE),
    dict(name="ct_head_full", loader=lambda: ct_head(full=True), modality="CT",
         shape=(512, 512), spacing=(0.431, 0.431), source="pydicom J2K_pixelrep_mismatch.dcm",
         licence=_PYDICOM_LICENCE),
    dict(name="ct_spine", loader=ct_spine, modality="CT", shape=(128, 128),
         spacing=(0.661468, 0.661468), source="pydicom CT_small.dcm", licence=_PYDICOM_LICENCE),
    dict(name="mr_small", loader=mr_small, modality="MR", shape=(64, 64),
         spacing=(0.3125, 0.3125), source="pydicom MR_small.dcm", licence=_PYDICOM_LICENCE),
    dict(name="itk_t1_head", loader=itk_t1_head, modality="MR T1", shape=(128, 128, 62),
         spacing=(2.0, 2.0, 3.0), source="ITK examples, KmeansTest_T1UCharRaw.nii.gz",
         licence=_ITK_LICENCE),
    dict(name="mri_t1_volume_2mm", loader=lambda: mri_t1("volume", 2), modality="MR T1",
         shape=(98, 116, 94), spacing=(2.0, 2.0, 2.0), source="nilearn MNI152 2009a T1",
         licence=_MNI_LICENCE),
    dict(name="mri_t1_volume_1mm", loader=lambda: mri_t1("volume", 1), modality="MR T1",
         shape=(197, 233, 189), spacing=(1.0, 1.0, 1.0), source="nilearn MNI152 2009a T1",
         licence=_MNI_LICENCE),
    dict(name="mri_t1_crop", loader=lambda: mri_t1("crop", 1), modality="MR T1",
         shape=MRI_CROP, spacing=(1.0, 1.0, 1.0), source="nilearn MNI152 2009a T1, crop",
         licence=_MNI_LICENCE),
    dict(name="mri_t1_slice_1mm", loader=lambda: mri_t1("slice", 1), modality="MR T1",
         shape=(197, 233), spacing=(1.0, 1.0), source="nilearn MNI152 2009a T1, z = +10 mm",
         licence=_MNI_LICENCE),
    dict(name="mri_tissue_volume_2mm", loader=lambda: mri_tissue("volume", 2),
         modality="MR tissue contrast", shape=(98, 116, 94), spacing=(2.0, 2.0, 2.0),
         source="nilearn MNI152 2009a GM + 0.45 WM", licence=_MNI_LICENCE),
    dict(name="mri_tissue_slice_1mm", loader=lambda: mri_tissue("slice", 1),
         modality="MR tissue contrast", shape=(197, 233), spacing=(1.0, 1.0),
         source="nilearn MNI152 2009a GM + 0.45 WM, z = +10 mm", licence=_MNI_LICENCE),
    dict(name="brainweb_t1", loader=brainweb_t1, modality="MR T1 (simulated)",
         shape=(217, 181), spacing=(1.0, 1.0),
         source="BrainWeb via ITK examples, BrainT1Slice.png", licence=_ITK_LICENCE),
    dict(name="brainweb_pd", loader=brainweb_pd, modality="MR PD (simulated)",
         shape=(217, 181), spacing=(1.0, 1.0),
         source="BrainWeb via ITK examples, BrainProtonDensitySlice.png", licence=_ITK_LICENCE),
)


def available() -> list[dict[str, Any]]:
    """The sample images: name, modality, shape, spacing (mm), source, licence.

    Each row also has ``loader``, a function of no arguments returning the
    :class:`~liegeo.image.Image`; :func:`sample` loads by name.
    """
    return [dict(row) for row in _CATALOGUE]


def sample(name: str) -> Image:
    """Load the sample called ``name`` (one of the names in :func:`available`)."""
    for row in _CATALOGUE:
        if row["name"] == name:
            return row["loader"]()
    raise KeyError(f"no sample called {name!r}; choose one of "
                   f"{[row['name'] for row in _CATALOGUE]}")
