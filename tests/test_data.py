"""Every sample loader: shape, spacing, dtype and physically plausible intensities."""

import numpy as np
import pytest

from liegeo import data
from liegeo.mutual_information import mutual_information


@pytest.mark.parametrize("row", data.available(), ids=lambda r: r["name"])
def test_catalogue_rows_describe_what_the_loader_returns(row):
    img = row["loader"]()
    assert img.shape == row["shape"]
    # spacing listed to 3 decimals in the catalogue
    assert img.spacing == pytest.approx(row["spacing"], abs=1e-3)
    assert img.array.dtype == np.float32
    assert np.isfinite(img.array).all()
    assert img.name == row["name"]
    for key in ("modality", "source", "licence"):
        assert row[key]
    assert data.sample(row["name"]).shape == img.shape


def test_head_ct_is_in_hounsfield_units():
    full = data.ct_head(full=True)
    # air between the scanner's reconstruction circle and the head (left edge,
    # middle rows): −1000 HU within the noise of a CT (±30 HU)
    assert np.median(full.array[246:266, 2:12]) == pytest.approx(-1000, abs=30)
    # brain tissue at the centre is 20–60 HU; the skull is dense bone
    assert 0 < np.median(full.array[300:330, 240:270]) < 80
    assert (full.array > 1000).sum() > 1000
    small = data.ct_head()
    assert small.spacing == pytest.approx((0.862, 0.862))
    # the crop holds the head: bone (> 300 HU) in a sizeable fraction, air at corners
    assert (small.array > 300).mean() > 0.05
    assert small.array[0, 0] == pytest.approx(-1000, abs=30)


def test_spine_ct_is_in_hounsfield_units():
    img = data.ct_spine()
    a = img.array
    assert np.percentile(a, 5) < -700          # lung / air
    assert -150 < np.median(a) < 150           # soft tissue around water (0 HU)
    assert a.max() > 300                       # vertebral bone


def test_mri_volumes_slices_and_crop_share_one_anatomy():
    one = data.mri_t1("volume", 1)
    two = data.mri_t1("volume", 2)
    assert one.shape == (197, 233, 189) and two.shape == (98, 116, 94)
    assert 0 <= one.array.min() and one.array.max() <= 255
    # the 2 mm volume is the 2×2×2 block mean of the 1 mm one
    np.testing.assert_allclose(two.array[10, 20, 30],
                               one.array[20:22, 40:42, 60:62].mean(), rtol=1e-6)
    sl = data.mri_t1("slice", 1)
    np.testing.assert_array_equal(sl.array, one.array[:, :, data.MRI_SLICE_Z])
    crop = data.mri_t1("crop", 1)
    assert crop.shape == (128, 128, 70)
    assert (crop.array > 60).mean() > 0.5      # mostly brain


def test_tissue_contrast_is_a_different_contrast_of_the_same_anatomy():
    t1 = data.mri_t1("slice", 1)
    tissue = data.mri_tissue("slice", 1)
    brain = t1.array > 60
    # white matter (brightest in T1) is darker than grey matter in the tissue contrast
    wm = t1.array > np.percentile(t1.array[brain], 85)
    gm = brain & (t1.array < np.percentile(t1.array[brain], 30))
    assert tissue.array[wm].mean() < tissue.array[gm].mean()
    # still strongly dependent: MI clearly above that of a shifted copy
    aligned = mutual_information(t1, tissue)
    shifted = mutual_information(t1.array[:, 10:], tissue.array[:, :-10])
    assert aligned > shifted + 0.2


def test_bad_loader_arguments():
    with pytest.raises(ValueError, match="kind"):
        data.mri_t1("cube")
    with pytest.raises(ValueError, match="resolution"):
        data.mri_t1("volume", 3)
    with pytest.raises(ValueError, match="1 mm"):
        data.mri_t1("crop", 2)
    with pytest.raises(KeyError, match="no sample"):
        data.sample("ct_knee")


def test_brainweb_pair_is_shipped_with_its_licence_and_aligned():
    t1, pd = data.brainweb_t1(), data.brainweb_pd()
    assert t1.shape == pd.shape == (217, 181)
    licence = (data._SAMPLE_DIR / "LICENSE-ITK-Apache-2.0.txt").read_text()
    assert "Apache License" in licence and "Version 2.0" in licence
    # the two contrasts are aligned: MI is highest at zero shift among ±3 voxel shifts
    def shifted_mi(k):
        if k == 0:
            return mutual_information(t1, pd)
        return mutual_information(t1.array[:, k:], pd.array[:, :-k]) if k > 0 else \
            mutual_information(t1.array[:, :k], pd.array[:, -k:])
    values = {k: shifted_mi(k) for k in range(-3, 4)}
    assert max(values, key=values.get) == 0


def test_mri_loaders_do_not_import_nilearn():
    import subprocess
    import sys

    code = ("import sys; from liegeo import data; data.mri_t1('slice', 2); "
            "data.mri_tissue('slice', 2); print('nilearn' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
