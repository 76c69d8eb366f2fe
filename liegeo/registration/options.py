"""The defaults of :func:`liegeo.register`, each with the measurement behind it.

Units: rotations in radians, stretch and shear dimensionless, translations in units of
``L``, the fixed image's RMS radius (see :mod:`liegeo.registration.api`, 'Units of the
search').
"""

from __future__ import annotations

#: Pipelines :func:`register` runs by name: the group names of their stages,
#: in order, per image dimension (any single group of :data:`liegeo.groups.GROUPS`
#: whose ``space_dim`` is the image dimension is accepted too). ``"affine"``: every
#: orientation-preserving affine map (docs/MATH.md §7) — a similarity times SL(n) is
#: already any ``x ↦ M x + t`` with ``det M > 0`` (``M = (det M)^(1/n) · M'``,
#: ``det M' = 1``); the rigid stage first because (Sim(n), SL(n)) alone ended 0.95 mm off
#: (mean over the head) on the CT slice moved by 6°, scales 1.10 and 1.02 and a 4 % shear,
#: where rigid, Sim(n), SL(n) ended 0.032 mm off (MNI T1 slice 0.040 and 0.043 mm, the MNI
#: 2 mm volume 0.033 and 0.034 mm), at 1.4× the evaluations.
PIPELINES = {"rigid+SL": {2: ("SE2", "SL2"), 3: ("SE3", "SL3")},
             "affine": {2: ("SE2", "Sim2", "SL2"), 3: ("SE3", "Sim3", "SL3")}}

#: Passes over the stages of each pipeline (:func:`~liegeo.registration.plan.make_plan`'s
#: ``rounds``) when :func:`register` is not told: the stages alternate, each holding the
#: others fixed, so a pipeline of more stages needs more passes. On the CT slice moved by
#: 6°, scales 1.10 and 1.02 and a 4 % shear (det 1.122), ``affine`` ended 0.67 / 0.22 /
#: 0.013 mm off (mean over the head) after 3 / 4 / 6 passes, each run stopping at
#: :data:`XTOL_MM`; ``rigid+SL``'s three are measured in ``make_plan``'s docstring.
PIPELINE_ROUNDS = {"rigid+SL": 3, "affine": 6}

#: Default start-simplex step per coordinate (search units: 0.08 rad ≈ 4.6°,
#: 0.08·L of translation, 8 % stretch or shear) — about the size of the
#: offsets the paper starts from.
DEFAULT_STEP = 0.08

#: Default stopping diameter (mm): a run stops when the largest RMS displacement, over the
#: fixed image's foreground, between the best vertex's map and another vertex's falls below
#: it — one rule for both methods (:mod:`liegeo.registration.stopping`). Well below the
#: 0.1 mm accuracy asked of the CT registration.
XTOL_MM = 0.005

#: Fixed voxels sampled per level by default (all of them if fewer): the MI
#: of 2¹⁴ / 2¹⁵ voxels already locates the CT slice / the MRI volume to
#: ~0.01–0.03 mm, at half (2-D) to a thirtieth (3-D) of the cost of all voxels.
#: 2-D: 2¹⁵ (2026-12-24; 2¹⁴ before; subset seeds 0–9, alternated in one process):
#: BrainWeb T1/PD mean error 0.0277 → 0.0185 mm (largest 0.0397 → 0.0185: 2¹⁵ is its whole
#: foreground), the CT slice 0.0027 → 0.0020 mm, for 13–19 % more time a registration;
#: BrainWeb was at the line against ANTs' error (docs/PERFORMANCE.md §6c), and 2-D is far
#: inside a third of elastix's time. The turned and unturned off-centre crops
#: (benchmarks/bench_initialise.py) came out the same: 46 of 48 and 24 of 24.
#: 3-D: 2¹⁴, the finest level drawing from the foreground's steeper half
#: (:mod:`liegeo.registration.sampling`). Against 3·2¹³ (the default before; 2026-12-24,
#: subset seeds 0–29, the two alternated in one process): T1/tissue crop mean error
#: 0.0181 → 0.0188 mm (largest 0.028 → 0.033), MNI 2 mm volume 0.0040 → 0.0048, MNI
#: crop 0.0036 → 0.0038, the same evaluations, 12–15 % less time a registration (the
#: finest level's kernel is most of it) — every error still below the best of elastix
#: and ANTs (docs/PERFORMANCE.md §6), which is what the ⅓-of-elastix target asks. 2¹⁵
#: was more accurate still (seeds 0–9: T1/tissue crop 0.0147, MNI volume 0.0031, MNI
#: crop 0.0028 mm) at 2–23 % more time than 3·2¹³; sampling the whole foreground instead
#: of its steeper half was less accurate at 2¹⁵ (0.0259, 0.0049, 0.0048).
DEFAULT_SAMPLES = {2: 2 ** 15, 3: 2 ** 14}

#: Coarse levels only need to hand the next level a start within a fraction of
#: a voxel: they stop at this many (coarse) voxels. 0.5 instead of 0.05, with
#: :data:`FINE_STEP` and the Parzen MI: 30–35 % fewer evaluations in
#: all on the five cases of benchmarks/bench_peers.py (e.g. MNI crop 436 → 290,
#: mean of 4 subset seeds), the final error not worse (docs/PERFORMANCE.md §6b).
COARSE_XTOL_VOXELS = 0.5

#: The finest level, when it follows a coarser one, starts its simplex at this
#: fraction of the level-scaled step (:func:`make_plan`): it only refines the
#: coarse answer. With the Parzen MI (smooth in the pose) 0.25 and
#: :data:`COARSE_XTOL_VOXELS` 0.5 cut the evaluations by 30–35 % at the same
#: mean error over 4 seeds; with plain bins the same settings kept the
#: staircase's errors (2 mm volume 0.029 mm, docs/PERFORMANCE.md §6b).
FINE_STEP = 0.25

#: Fixed voxels sampled on the coarse levels when ``sampling`` is not given:
#: their answer is only the next level's start. 3-D: 2¹³ instead of 2¹⁵ cut
#: the whole registration of the MNI crop and the T1/tissue crop by a fifth to
#: a third, the final error unchanged within its run-to-run spread (0.01–0.05
#: mm); 2¹² instead of 2¹³ (with the Parzen MI, 4 subset seeds): MNI crop
#: 0.72 → 0.65 s, error 0.0121 → 0.0115 mm; 2 mm volume 0.58 → 0.56 s, 0.0145 mm
#: both; T1/tissue crop 0.0361 mm both, 318 → 297 evaluations. But 2¹² left the
#: coarse level 16–23° off on 3 of 6 subset seeds of a turned off-centre crop
#: (tests/test_initialise.py), which only a finest level of broad basin climbed
#: out of; 2¹³: at most 7.5° off, and the finest level's edge samples
#: (:mod:`liegeo.registration.sampling`) recover all 6, at ~3–5 % more time. 2-D: unchanged
#: (2¹³ made the CT slice's error 0.012 instead of 0.007 mm).
COARSE_SAMPLES = {2: 2 ** 14, 3: 2 ** 13}

#: Steps of the refinement passes of a pipeline, relative to the first pass.
REFINE_STEP = 0.25

#: Starts of the first stage when ``init`` is not given and that stage's group
#: has a translation part (:func:`liegeo.registration.start.initial_transform`): the
#: first level runs from each, the run of highest MI is kept. The moments' start
#: carries the capture range: from the identity alone 26 of 36 random starts of
#: 10–90° were recovered on the MNI volume, with the moments' start 36/36
#: (benchmarks/bench_peers.py). The coarse translation grid ("shift", which holds
#: the identity as its centre point) covers other fields of view, where the centres
#: of mass mislead: on the off-centre crops of benchmarks/bench_initialise.py
#: ("identity", "moments") recovered 17/24 in 2-D and 5/6 in 3-D, ("shift",
#: "moments") 24/24 and 6/6, for ~10 ms (2-D slices) to ~50 ms (3-D crop) more a
#: registration (the grid's 81 or 125 points on 4× coarser images; the wrong-optimum
#: check reuses those images). Groups with no translation start at the identity.
#: Neither start turns: a crop that is also turned by 20–120° ends wrong from both; the
#: wrong-optimum check's grid of turns then finds its pose and, with ``init`` not given,
#: ``register`` runs again from there (:mod:`liegeo.registration.again`): 46 of 48 such
#: crops recovered, 0 before (docs/PERFORMANCE.md §7).
#: One default for both routes, ``register`` and ``liegeo register`` (which used to
#: start from "centre" alone): "shift"'s grid is centred on "centre" (the array centres
#: together, the axes turned as the files orient them), so scanner files keep the
#: orientation they carry and the grid adds other fields of view — on the off-centre
#: crop of tests/test_cli_register.py "centre" alone ends 68 mm off, this default on it.
DEFAULT_INIT = ("shift", "moments")

#: Histogram bins per image when :func:`register` is not given ``bins``: the coarse
#: levels' (their answer is only the next level's start; 2¹³ voxels in 3-D fill
#: 32² cells) and the finest level's, per image dimension. Mean error (mm) over
#: subset seeds 0–5 with the finest level sampling the foreground
#: (``finest_samples="foreground"``), finest bins in 3-D 32 / 64 / 96 / 128: MNI 2 mm volume
#: 0.0081 / 0.0053 / 0.0046 / 0.0048, MNI crop 0.0105 / 0.0053 / 0.0043 / 0.0037,
#: T1/tissue crop 0.0333 / 0.0255 / 0.0233 / 0.0218, the same evaluations, each a few
#: % dearer. The window, 4 bins wide, is narrower in intensity and the MI's peak in
#: the pose sharper; so is its basin: from a coarse level left 23° off (a turned
#: off-centre crop, tests/test_initialise.py) 32–96 bins climbed to the truth and 128
#: stayed there, hence 96. 2-D keeps 32: at 128 bins the CT slice gained (0.0041 →
#: 0.0020 mm, seeds 0–3) but the BrainWeb T1/PD pair lost (0.031 → 0.084; 64 bins:
#: 0.052), its 2¹⁴ samples of two contrasts too few for the finer cells. Robustness
#: measured: docs/PERFORMANCE.md §6b.
COARSE_BINS = 32
FINEST_BINS = {2: 32, 3: 96}

#: Joint-histogram estimator of :func:`register`'s MI by default
#: (:data:`liegeo.mutual_information.HISTOGRAMS`): the cubic B-spline Parzen
#: window. Mean error over 4 subset seeds (with :data:`FINE_STEP` and
#: :data:`COARSE_XTOL_VOXELS`; plain bins and the old stops in brackets): MNI
#: 2 mm volume 0.015 (0.033) mm, BrainWeb T1/PD 0.031 (0.060), CT slice 0.004
#: (0.012), T1/tissue crop 0.036 (0.041), MNI crop 0.012 (0.011), at 30–35 %
#: fewer evaluations (docs/PERFORMANCE.md §6b).
DEFAULT_HISTOGRAM = "parzen"
