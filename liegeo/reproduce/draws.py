"""Seeded known transforms, drawn from stated ranges (fixed→moving, mm, homogeneous).

Table I's 50 trials "do not include cases in which the solutions are in the
neighborhood of a local coordinate singularity" (paper, Section IV); the
ranges below say what that means here:

* SE(3) (Euler z-y-x chart, singular at pitch ±90°): a rotation of
  :data:`ROTATION_DEG` about a uniformly random axis — so ``|pitch| ≤ 12°`` — and a
  translation of :data:`TRANSLATION_MM` in a uniformly random direction.
* SL(2) (Iwasawa chart ``Rot(θ) diag(eᵃ, e⁻ᵃ) [[1, b], [0, 1]]``, whose θ is
  kept in [0, 2π) by a chart: singular at θ ≡ 0): θ in :data:`SL2_ANGLE_DEG`
  (positive, away from the seam), ``|a|, |b|`` in :data:`STRETCH`.
* SL(3): a rotation of :data:`ROTATION_DEG` about a random axis times ``expm``
  of a traceless upper-triangular ``X`` with diagonal (stretch) and
  off-diagonal (shear) entries of magnitude in :data:`STRETCH`.

Every draw takes a :class:`numpy.random.Generator`; :func:`trial_rng` makes
one from ``(seed, experiment, group, trial)``, so a trial's transform does not
depend on how many trials run, in which order, or where.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

#: Rotation angle range (degrees) of SE(3) and SL(3) trials: a typical
#: head-positioning error, like the paper's examples (its eqs. 49–51).
ROTATION_DEG = (3.0, 12.0)

#: Translation range (mm) of SE(3) trials (2–6 voxels of the 1 mm MRI crop).
TRANSLATION_MM = (2.0, 6.0)

#: SL(2)'s rotation θ (degrees): positive and ≥ 5°, away from the θ ≡ 0 seam.
SL2_ANGLE_DEG = (5.0, 15.0)

#: Magnitude range of each stretch (log of the factor) and shear coordinate.
STRETCH = (0.02, 0.08)

#: Fig. 3: ``|θ|`` range (degrees) of SL(2) trials drawn *at* the seam, either sign.
SEAM_ANGLE_DEG = (2.0, 12.0)

#: Gimbal lock: how close (degrees) the truth's Euler pitch is to ±90°.
GIMBAL_MARGIN_DEG = 5.0

#: Gimbal-lock trials start this far (rotation degrees, translation mm) from the
#: truth, so the start is near the singularity too.
GIMBAL_START_OFFSET = ((2.0, 5.0), (1.0, 3.0))


def trial_rng(seed: int, experiment: str, group: str, trial: int) -> np.random.Generator:
    """An independent generator per ``(seed, experiment, group, trial)`` (names hashed by CRC32)."""
    words = [int(seed), zlib.crc32(experiment.encode()), zlib.crc32(group.encode()), int(trial)]
    return np.random.default_rng(words)


def _signed(rng: np.random.Generator, bounds: tuple[float, float], size=None) -> NDArray:
    """Magnitudes uniform in ``bounds``, each with a random sign."""
    mag = rng.uniform(*bounds, size=size)
    return mag * rng.choice([-1.0, 1.0], size=size)


def _unit(rng: np.random.Generator, n: int) -> NDArray:
    v = rng.normal(size=n)
    return v / np.linalg.norm(v)


def rigid(rotation_deg: float, axis: NDArray, translation: NDArray) -> NDArray:
    """``[[R, t], [0, 1]]`` with ``R`` the rotation by ``rotation_deg`` about ``axis``."""
    d = len(translation)
    m = np.eye(d + 1)
    if d == 3:
        m[:3, :3] = Rotation.from_rotvec(math.radians(rotation_deg) * np.asarray(axis)).as_matrix()
    else:
        m[:2, :2] = rotation_2d(math.radians(rotation_deg))
    m[:d, d] = translation
    return m


def rotation_2d(theta: float) -> NDArray:
    """The 2×2 rotation by ``theta`` radians."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def iwasawa_2d(theta: float, a: float, b: float) -> NDArray:
    """Homogeneous 3×3 of ``Rot(θ) · diag(eᵃ, e⁻ᵃ) · [[1, b], [0, 1]]`` (θ in radians)."""
    m = np.eye(3)
    m[:2, :2] = rotation_2d(theta) @ np.diag([math.exp(a), math.exp(-a)]) @ np.array(
        [[1.0, b], [0.0, 1.0]])
    return m


def draw_se3(rng: np.random.Generator, rotation_deg: tuple[float, float] = ROTATION_DEG,
             translation_mm: tuple[float, float] = TRANSLATION_MM) -> NDArray:
    """A rigid 4×4 motion: random axis, angle and translation length uniform in the ranges."""
    angle = rng.uniform(*rotation_deg)
    return rigid(angle, _unit(rng, 3), rng.uniform(*translation_mm) * _unit(rng, 3))


def draw_sl2(rng: np.random.Generator, angle_deg: tuple[float, float] = SL2_ANGLE_DEG,
             stretch: tuple[float, float] = STRETCH, signed_angle: bool = False) -> NDArray:
    """A 3×3 SL(2) element from Iwasawa coordinates drawn in the ranges (θ > 0 unless signed)."""
    theta = _signed(rng, angle_deg) if signed_angle else rng.uniform(*angle_deg)
    a, b = _signed(rng, stretch, size=2)
    return iwasawa_2d(math.radians(theta), a, b)


def draw_sl3(rng: np.random.Generator, rotation_deg: tuple[float, float] = ROTATION_DEG,
             stretch: tuple[float, float] = STRETCH) -> NDArray:
    """A 4×4 SL(3) element ``R · expm(X)``, X traceless upper triangular (stretch, shear)."""
    a1, a2, b1, b2, b3 = _signed(rng, stretch, size=5)
    x = np.array([[a1, b1, b2], [0.0, a2, b3], [0.0, 0.0, -a1 - a2]])
    m = rigid(rng.uniform(*rotation_deg), _unit(rng, 3), np.zeros(3))
    m[:3, :3] = m[:3, :3] @ expm(x)
    return m


def draw_gimbal(rng: np.random.Generator) -> tuple[NDArray, NDArray]:
    """``(truth, start)`` of an SE(3) trial at gimbal lock.

    The truth's Euler z-y-x angles: yaw and roll uniform in ±30°, pitch within
    :data:`GIMBAL_MARGIN_DEG` of ±90°; translation as Table I. The start is the
    truth composed with a small random rigid motion (:data:`GIMBAL_START_OFFSET`).
    """
    pitch = rng.choice([-1.0, 1.0]) * (90.0 - rng.uniform(0.0, GIMBAL_MARGIN_DEG))
    yaw, roll = rng.uniform(-30.0, 30.0, size=2)
    truth = np.eye(4)
    truth[:3, :3] = Rotation.from_euler("ZYX", [yaw, pitch, roll], degrees=True).as_matrix()
    truth[:3, 3] = rng.uniform(*TRANSLATION_MM) * _unit(rng, 3)
    (r_lo, r_hi), (t_lo, t_hi) = GIMBAL_START_OFFSET
    offset = draw_se3(rng, (r_lo, r_hi), (t_lo, t_hi))
    return truth, offset @ truth


def draw_table1(group: str, rng: np.random.Generator) -> NDArray:
    """The Table I truth of ``group`` ("SE3", "SL2" or "SL3")."""
    draws = {"SE3": draw_se3, "SL2": draw_sl2, "SL3": draw_sl3}
    if group not in draws:
        raise ValueError(f"Table I has groups {list(draws)}, got {group!r}")
    return draws[group](rng)
