"""Landmarks: point-based registration and the errors a clinician asks about first.

A *fiducial* is a point located in both images (a skin marker, an anatomical
landmark); its localisation is off by the fiducial localisation error (FLE).
Registering the fiducials by least squares leaves a residual, the fiducial
registration error (FRE); what matters is the error at a *target* — any other
point of interest — the target registration error (TRE). Fitzpatrick, West and
Maurer (IEEE TMI 17(5), 1998) gave, for independent isotropic FLE and to first
order, the expected squares in 3-D; the same argument in the plane (one rotation
axis, normal to it) gives the ``D = 2`` case, which the paper does not state
(both are checked by simulation in tests/test_landmarks.py):

    ⟨FRE²⟩    ≈ (1 − (D + 1)/(2N)) · FLE²            (3-D: 1 − 2/N)
    ⟨TRE²(r)⟩ ≈ (FLE²/N) · (1 + (1/D) Σ_k d_k²/f_k²)

with ``FLE²`` the mean squared localisation error (all ``D`` coordinates
together), ``N`` fiducials, and for each principal axis ``k`` of the fiducial
configuration (three in 3-D; in 2-D the one axis normal to the plane) ``d_k`` the
distance of the target from that axis through the fiducials' centroid and
``f_k`` the RMS distance of the fiducials from it.

Transforms follow :mod:`liegeo.warp`: a homogeneous matrix ``T`` maps fixed
coordinates (mm, origin at the image centre) to moving ones, so the fiducials
satisfy ``y_k ≈ T x_k``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liegeo.image import Image, as_image


def _points(p: ArrayLike, name: str, ndim: int | None = None) -> NDArray[np.float64]:
    a = np.asarray(p, dtype=float)
    if a.ndim != 2 or a.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have shape (N, 2) or (N, 3), got {a.shape}")
    if ndim is not None and a.shape[1] != ndim:
        raise ValueError(f"{name} are {a.shape[1]}-D, expected {ndim}-D")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def _matrix(T: ArrayLike, d: int) -> NDArray[np.float64]:
    m = np.asarray(T, dtype=float)
    if m.shape != (d + 1, d + 1):
        raise ValueError(f"a {d}-D transform must be a {d + 1}×{d + 1} matrix, got {m.shape}")
    return m


def apply(T: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """``T x`` for every row ``x`` of ``points`` (shape ``(N, d)``, mm); shape ``(N, d)``."""
    x = _points(points, "points")
    m = _matrix(T, x.shape[1])
    return x @ m[:-1, :-1].T + m[:-1, -1]


def point_register(fixed: ArrayLike, moving: ArrayLike, scale: bool = False
                   ) -> NDArray[np.float64]:
    """Least-squares rigid (or similarity) map of ``fixed`` points onto ``moving`` points.

    Minimises ``Σ ‖T x_k − y_k‖²`` over rotations and translations (Arun, Huang & Blostein
    1987; Kabsch 1976), with a uniform scale too when ``scale`` (Umeyama 1991): the rotation
    is ``U diag(1, …, 1, det(U Vᵀ)) Vᵀ`` from the SVD ``U S Vᵀ`` of the centred
    cross-covariance ``Σ (y_k − ȳ)(x_k − x̄)ᵀ``; the sign keeps ``det R = +1``.

    Parameters
    ----------
    fixed, moving : array_like, shape ``(N, d)``, d = 2 or 3
        Corresponding points (mm): ``moving[k]`` is where ``fixed[k]`` is seen in the
        moving image. At least ``d`` points, not all on one line.
    scale : bool
        Fit ``s R x + t`` instead of ``R x + t``.

    Returns
    -------
    ndarray, shape ``(d+1, d+1)``
        Homogeneous fixed → moving matrix.
    """
    x = _points(fixed, "fixed points")
    y = _points(moving, "moving points", x.shape[1])
    n, d = x.shape
    if y.shape[0] != n:
        raise ValueError(f"{n} fixed points but {y.shape[0]} moving points")
    if n < d:
        raise ValueError(f"{d}-D point registration needs at least {d} points, got {n}")
    xc, yc = x - x.mean(axis=0), y - y.mean(axis=0)
    u, s, vt = np.linalg.svd(yc.T @ xc)
    # 3-D: points on one line leave the turn about it free; 2-D: only coincident points do
    if s[1 if d == 3 else 0] <= 1e-12 * max(s[0], 1e-300):
        raise ValueError("the points are (nearly) collinear or coincident: no unique rotation")
    sign = np.ones(d)
    sign[-1] = np.sign(np.linalg.det(u @ vt)) or 1.0
    rot = (u * sign) @ vt
    c = float(s @ sign / np.sum(xc ** 2)) if scale else 1.0
    T = np.eye(d + 1)
    T[:d, :d] = c * rot
    T[:d, d] = y.mean(axis=0) - c * rot @ x.mean(axis=0)
    return T


def fre(T: ArrayLike, fixed: ArrayLike, moving: ArrayLike) -> float:
    """Fiducial registration error: RMS of ``‖T x_k − y_k‖`` over the fiducials (mm)."""
    r = apply(T, fixed) - _points(moving, "moving points")
    return float(np.sqrt(np.mean(np.sum(r ** 2, axis=1))))


def tre(estimate: ArrayLike, truth: ArrayLike, targets: ArrayLike) -> NDArray[np.float64]:
    """Target registration error ``‖T_est r − T_true r‖`` at each target (mm), shape ``(M,)``."""
    return np.linalg.norm(apply(estimate, targets) - apply(truth, targets), axis=1)


def tre_map(estimate: ArrayLike, truth: ArrayLike, image: Image | ArrayLike) -> NDArray:
    """:func:`tre` at every voxel centre of ``image``'s (fixed) grid, shape ``image.shape`` (mm)."""
    img = as_image(image)
    grid = img.physical_grid().reshape(-1, img.ndim)
    return tre(estimate, truth, grid).reshape(img.shape)


def _axes_terms(fiducials: NDArray, targets: NDArray) -> tuple[NDArray, NDArray]:
    """``d_k²`` per target (shape ``(M, K)``) and ``f_k²`` (shape ``(K,)``), K rotation axes."""
    centre = fiducials.mean(axis=0)
    xc, rc = fiducials - centre, targets - centre
    if fiducials.shape[1] == 2:              # one rotation axis, normal to the plane
        return np.sum(rc ** 2, axis=1)[:, None], np.array([np.mean(np.sum(xc ** 2, axis=1))])
    _, axes = np.linalg.eigh(xc.T @ xc)      # principal axes, as columns

    def off_axis(p: NDArray) -> NDArray:     # squared distance of each row from each axis
        return np.sum(p ** 2, axis=1)[:, None] - (p @ axes) ** 2
    return off_axis(rc), off_axis(xc).mean(axis=0)


def expected_tre2(fiducials: ArrayLike, targets: ArrayLike, fle2: float) -> NDArray:
    """Fitzpatrick, West & Maurer's ⟨TRE²(r)⟩ (mm²) at each target, shape ``(M,)``.

    ``(fle2 / N) · (1 + (1/D) Σ_k d_k² / f_k²)`` (module docstring); ``fle2`` is the
    expected squared fiducial localisation error (mm², all ``D`` coordinates, isotropic).
    First order in FLE / (fiducial spread), as the paper's derivation.
    """
    x = _points(fiducials, "fiducials")
    r = _points(targets, "targets", x.shape[1])
    if fle2 < 0:
        raise ValueError(f"fle2 is a mean square (mm²), ≥ 0; got {fle2!r}")
    d2, f2 = _axes_terms(x, r)
    n, dim = x.shape
    return fle2 / n * (1.0 + np.sum(d2 / f2, axis=1) / dim)


def expected_fre2(n: int, ndim: int, fle2: float) -> float:
    """Fitzpatrick, West & Maurer's ⟨FRE²⟩ ≈ (1 − (D + 1)/(2N)) · FLE² (mm²).

    The least-squares fit of a rigid motion (``D(D+1)/2`` parameters) to ``N·D`` noisy
    coordinates leaves ``N·D − D(D+1)/2`` degrees of freedom in the residual.
    """
    if ndim not in (2, 3):
        raise ValueError(f"ndim must be 2 or 3, got {ndim!r}")
    if n < ndim:
        raise ValueError(f"{ndim}-D point registration needs at least {ndim} points, got {n}")
    return (1.0 - (ndim + 1) / (2.0 * n)) * fle2


def simulate(fiducials: ArrayLike, targets: ArrayLike, truth: ArrayLike, fle_rms: float,
             trials: int, seed: int = 0) -> dict[str, NDArray | float]:
    """Monte-Carlo FRE and TRE of point-based rigid registration under isotropic Gaussian FLE.

    Each trial adds independent noise of RMS ``fle_rms`` (mm, all coordinates together) to
    the fiducials in the fixed image and to their images ``truth · x_k`` in the moving one,
    fits :func:`point_register` and measures FRE and the TRE at every target.

    Returns
    -------
    dict
        ``fre2``: mean FRE² (mm²); ``tre2``: mean TRE² per target, shape ``(M,)`` (mm²);
        ``fle2``: the FLE² the noise has, counting both images (``2 fle_rms²``, what the
        Fitzpatrick formulas take when both sets of fiducials are localised);
        ``fre``, ``tre``: every trial's FRE (shape ``(trials,)``) and TRE (``(trials, M)``), mm.
    """
    x = _points(fiducials, "fiducials")
    r = _points(targets, "targets", x.shape[1])
    T = _matrix(truth, x.shape[1])
    if trials < 1 or fle_rms < 0:
        raise ValueError(f"need trials ≥ 1 and fle_rms ≥ 0, got {trials!r}, {fle_rms!r}")
    rng = np.random.default_rng(seed)
    sigma = fle_rms / np.sqrt(x.shape[1])     # per coordinate
    y = apply(T, x)
    fres, tres = np.empty(trials), np.empty((trials, len(r)))
    for i in range(trials):
        xn = x + rng.normal(0.0, sigma, x.shape)
        yn = y + rng.normal(0.0, sigma, y.shape)
        est = point_register(xn, yn)
        fres[i], tres[i] = fre(est, xn, yn), tre(est, T, r)
    return {"fre2": float(np.mean(fres ** 2)), "tre2": np.mean(tres ** 2, axis=0),
            "fle2": 2.0 * fle_rms ** 2, "fre": fres, "tre": tres}


def skin_markers(image: Image | ArrayLike, threshold: float, n: int, start_deg: float = 0.0,
                 span_deg: float = 360.0) -> NDArray[np.float64]:
    """``n`` fiducials on the outline of a 2-D head, as skin markers would be placed.

    From the centroid of the voxels above ``threshold``, along ``n`` directions spread
    evenly over ``span_deg`` degrees from ``start_deg`` (0° along array axis 0, 90° along
    axis 1), the last point still inside the head (steps of a quarter voxel).

    Returns
    -------
    ndarray, shape ``(n, 2)``
        Marker positions in mm (:mod:`liegeo.warp` coordinates).
    """
    img = as_image(image)
    if img.ndim != 2:
        raise ValueError(f"skin_markers places markers on a 2-D image, got {img.ndim}-D")
    if n < 2:
        raise ValueError(f"need at least 2 markers, got {n!r}")
    inside = img.array > threshold
    if not inside.any():
        raise ValueError(f"no voxel above threshold {threshold!r}")
    spacing, centre = np.asarray(img.spacing), (np.asarray(img.shape) - 1) / 2
    centroid = (np.argwhere(inside).mean(axis=0) - centre) * spacing
    full = np.isclose(span_deg % 360.0, 0.0)
    angles = np.radians(start_deg + span_deg * np.arange(n) / (n if full else n - 1))
    step = 0.25 * spacing.min()
    radii = np.arange(0.0, np.hypot(*img.extent_mm), step)
    out = np.empty((n, 2))
    for k, a in enumerate(angles):
        ray = centroid + radii[:, None] * [np.cos(a), np.sin(a)]
        idx = np.rint(ray / spacing + centre).astype(int)
        ok = np.all((idx >= 0) & (idx < img.shape), axis=1)
        hit = np.zeros(len(ray), bool)
        hit[ok] = inside[idx[ok, 0], idx[ok, 1]]
        out[k] = ray[np.flatnonzero(hit)[-1]]
    return out
