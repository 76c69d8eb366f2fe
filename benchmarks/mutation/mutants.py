"""Hand-written mutants: realistic bugs, one line each, and the tests that should catch them.

Each mutant is ``(id, file, original, mutated, tests, note)``: ``original`` must
occur exactly once in ``file`` (else the mutant is reported "stale" and not
counted — the code moved on); ``tests`` are the test files run against it.
``FIRST_AUDIT_SURVIVORS`` marks the bugs that a first audit of the suite
found uncaught; each has had a test written for it since.
"""

# test_nelder_mead_geometric.py is left out: 140 s a run on 2 shared cores
NM = ["tests/test_nelder_mead_trial_points.py", "tests/test_nelder_mead_scipy_parity.py"]
# (test files missing from the tree are dropped by run_mutants.py)
GROUPS3 = ["tests/test_rotations.py", "tests/test_group_laws.py",
           "tests/test_group_laws.py"]
RIGID = ["tests/test_rigid.py", "tests/test_group_laws.py", "tests/test_group_laws.py"]
SL = ["tests/test_special_linear.py", "tests/test_group_laws.py",
      "tests/test_group_laws.py"]
MI = ["tests/test_mutual_information.py", "tests/test_image_io.py"]
IO = ["tests/test_image_io.py", "tests/test_world.py"]
WARP = ["tests/test_warp.py"]
REG = ["tests/test_registration.py"]
HIST = ["tests/test_history.py", "tests/test_nelder_mead_robustness.py"]
INIT = ["tests/test_initialise.py"]

#: Ids of the bugs the suite's first audit did not catch (each now has its test).
FIRST_AUDIT_SURVIVORS = {
            "nm-expand-alpha", "nm-outside-contraction-alpha", "nm-inside-contraction-alpha",
            "dicom-row-col-swapped", "rms-radius-n2", "downsample-even-floor",
            "save-drops-restarts", "load-centroid-from-simplex", "intensity-range-ignores-valid",
            "mi-moving-valid-ignored"}

MUTANTS = [
    # ------------------------------------------------------------ Nelder–Mead
    ("nm-expand-alpha", "liegeo/nelder_mead.py",
     "-(alpha * gamma)", "-gamma", NM, "expansion point ignores α (α = 1 hides it)"),
    ("nm-outside-contraction-alpha", "liegeo/nelder_mead.py",
     "-(alpha * beta), beta]", "-beta, beta]", NM, "outside contraction ignores α"),
    ("nm-inside-contraction-alpha", "liegeo/nelder_mead.py",
     "-(alpha * beta), beta]", "-(alpha * beta), alpha * beta]", NM,
     "inside contraction scaled by α"),
    ("nm-shrink-dropped", "liegeo/nelder_mead.py",
     "space.exp_at(X[0], delta * space.log_at(X[0], X[1:]))",
     "space.exp_at(X[0], space.log_at(X[0], X[1:]))", NM, "shrink leaves the simplex as is"),
    ("nm-outside-accept-strict", "liegeo/nelder_mead.py",
     "if fc <= fr:", "if fc < fr:", NM, "outside contraction: tie goes to shrink"),
    ("nm-expand-accept-tie", "liegeo/nelder_mead.py",
     "if fe < fr:", "if fe <= fr:", NM, "expansion accepted on a tie"),
    ("nm-reflect-accept-tie", "liegeo/nelder_mead.py",
     "elif fr < fn:", "elif fr <= fn:", NM, "reflection accepted on a tie with x_n"),
    ("nm-inside-accept-tie", "liegeo/nelder_mead.py",
     "if fc < fw:", "if fc <= fw:", NM, "inside contraction accepted on a tie"),
    ("nm-centroid-all-vertices", "liegeo/nelder_mead.py",
     "centroid = space.mean(X[:-1])", "centroid = space.mean(X)", NM,
     "centroid includes the worst vertex"),
    ("nm-restart-not-counted", "liegeo/nelder_mead.py",
     "self.restarts += 1", "self.restarts += 0", HIST, "restarts happen but are not counted"),
    # ------------------------------------------------------------ history files
    ("save-drops-restarts", "liegeo/nelder_mead.py",
     '"restarts": int(self.restarts)}', '"restarts": 0}', HIST,
     "save/load loses the restart count"),
    ("load-centroid-from-simplex", "liegeo/history.py",
     'centroid=arrays["history_centroid"][k],', 'centroid=arrays["history_simplex"][k][0],',
     HIST, "load puts the best vertex where the centroid was"),
    ("load-trials-all-accepted", "liegeo/history.py",
     "float(f), bool(accepted)))", "float(f), True))", HIST, "load marks every trial accepted"),
    # ------------------------------------------------------------ groups
    ("so3-log-sign-branch-one", "liegeo/groups/rotations.py",
     "x, y, z, s = (-c for c in q) if q[3] < 0.0 else q", "x, y, z, s = q", GROUPS3,
     "single-matrix log keeps q with s < 0 (angle > π)"),
    ("so3-log-sign-branch-many", "liegeo/groups/rotations.py",
     "q = np.where(q[..., 3:] < 0.0, -q, q)", "q = np.where(q[..., 3:] > 0.0, -q, q)",
     GROUPS3, "batched log takes the wrong quaternion sign"),
    ("so2-log-half-turn", "liegeo/groups/rotations.py",
     "math.atan2(0.5 * (r10 - r01) + 0.0,", "math.atan2(0.5 * (r10 - r01),", GROUPS3,
     "half turn may come out as −π instead of π"),
    ("se2-vinv-sign", "liegeo/groups/rigid.py",
     "return c * p - h[..., None] * Jp", "return c * p + h[..., None] * Jp", RIGID,
     "SE(2) log: wrong sign of the J term"),
    ("se-inverse-translation", "liegeo/groups/rigid.py",
     "_assemble(Rt, -(Rt @ a[..., :n, n, None])[..., 0])",
     "_assemble(Rt, -(a[..., :n, n, None])[..., 0])", RIGID, "inverse forgets to rotate −p"),
    ("sl2-exp-series-coefficient", "liegeo/groups/special_linear.py",
     "1.0 + d * (1 / 2 + d * (1 / 24 + d / 720))", "1.0 + d * (1 / 2 + d * (1 / 12 + d / 720))",
     SL, "Taylor series of cosh: wrong 4th-order coefficient"),
    # (the sign of the series' cubic term would be an equivalent mutant: with
    # |u| < LOG_SERIES_TOL = 1e-5 it changes f by < 1.2e-16, below rounding)
    ("sl2-log-series-linear", "liegeo/groups/special_linear.py",
     "u * (-1 / 3 + u * (2 / 15 - u * 2 / 35))", "u * (-1 / 6 + u * (2 / 15 - u * 2 / 35))",
     SL, "log series near the identity: wrong linear coefficient"),
    # ------------------------------------------------------------ images, MI
    ("mi-bin-scale", "liegeo/mutual_information.py",
     "scale = bins / (hi - lo)", "scale = (bins - 1) / (hi - lo)", MI,
     "last bin holds only the maximum"),
    ("mi-entropy-normaliser", "liegeo/mutual_information.py",
     "np.dot(c, np.log(c)) / n)", "np.dot(c, np.log(c)) / c.size)", MI,
     "entropy divides by the number of bins"),
    ("intensity-range-ignores-valid", "liegeo/image.py",
     "values = self.array if self.valid is None else self.array[self.valid]",
     "values = self.array", MI, "range taken over invalid voxels too"),
    ("mi-moving-valid-ignored", "liegeo/mutual_information.py",
     "if self.moving.valid is not None and inside.any():", "if False:", MI,
     "invalid moving voxels enter the histogram"),
    # ------------------------------------------------------------ loading
    ("dicom-row-col-swapped", "liegeo/io.py",
     "        return array, (row, col)\n", "        return array, (col, row)\n", IO,
     "2-D DICOM: row and column spacing swapped"),
    ("dicom-series-row-col-swapped", "liegeo/dicom_series.py",
     '{"spacing": (float(even), *pixel), **geometry}',
     '{"spacing": (float(even), *pixel[::-1]), **geometry}', IO,
     "DICOM series: row and column spacing swapped"),
    ("dicom-thickness-first", "liegeo/io.py",
     'ds.get("SpacingBetweenSlices", ds.get("SliceThickness", 1.0))',
     'ds.get("SliceThickness", 1.0)', IO, "multi-frame DICOM: thickness used as spacing"),
    # ------------------------------------------------------------ warp, registration
    ("warp-translation-not-scaled", "liegeo/warp.py",
     "(m[:d, d] * scale + centre)[:, None]", "(m[:d, d] + centre)[:, None]", WARP,
     "translation in mm used as voxels"),
    ("warp-inside-open-upper", "liegeo/warp.py",
     "inside = np.all((j >= 0) & (j <= upper), axis=0)",
     "inside = np.all((j >= 0) & (j < upper), axis=0)", WARP,
     "last row/column counted outside"),
    ("to-matrix-order", "liegeo/warp.py",
     "            out = out @ m\n", "            out = m @ out\n", WARP,
     "chain composed in the wrong order"),
    ("rms-radius-n2", "liegeo/registration/pyramid.py",
     "((n * n - 1) / 12.0) * s * s", "((n * n) / 12.0) * s * s", REG,
     "RMS radius of a continuum, not of the voxel centres"),
    ("downsample-even-floor", "liegeo/registration/pyramid.py",
     "start = ((n - 1) - (m - 1) * factor) / 2", "start = ((n - 1) - (m - 1) * factor) // 2",
     REG, "coarse centres off by half a voxel on even sizes"),
    ("register-init-not-scaled", "liegeo/registration/problem.py",
     "return g.check(S_inv @ init @ S)", "return g.check(init)", REG,
     "init translation taken in search units"),
    # ------------------------------------------------------------ initialisation
    ("init-translation-direction", "liegeo/registration/start.py",
     "T[:d, d] = c_moving - R @ c_fixed", "T[:d, d] = c_fixed - R @ c_moving", INIT,
     "start maps moving to fixed (the inverse)"),
    ("init-moments-no-sign-choice", "liegeo/registration/start.py",
     "        if np.linalg.det(R) > 0:\n            out.append(R)\n",
     "        if np.linalg.det(R) > 0:\n            out.append(R)\n            break\n", INIT,
     "principal axes: only the first proper sign choice tried"),
    ("init-shift-grid-off-by-one", "liegeo/registration/start.py",
     "SHIFT_STEPS = {2: 4, 3: 2}", "SHIFT_STEPS = {2: 1, 3: 1}", INIT,
     "the translation-grid start searches a 3×3 grid instead of 9×9"),
    # ------------------------------------------------------------ Parzen MI, the check
    ("parzen-fused-no-half-shift", "liegeo/fused_mi.py",
     "    u = x - 0.5\n", "    u = x\n", ["tests/test_parzen_mi.py"],
     "fused Parzen window centred on the bin edge, not its centre"),
    ("parzen-numpy-no-half-shift", "liegeo/mutual_information.py",
     "bins + 2.0) - 0.5", "bins + 2.0)", ["tests/test_parzen_mi.py"],
     "reference Parzen window centred on the bin edge, not its centre"),
    ("check-no-half-turn", "liegeo/registration/check.py",
     "for i, A in enumerate(turns)]", "for i, A in enumerate(turns[:0])]",
     ["tests/test_registration_optimum_check.py"],
     "the wrong-optimum check never tries the result turned by 180°"),
    # ------------------------------------------------------------ both cores
    ("fused-interior-cubic-offset", "liegeo/fused_mi.py",
     "values[p] = _cubic_3d(coeffs, f0 - 1, f1 - 1, f2 - 1,",
     "values[p] = _cubic_3d(coeffs, f0, f1 - 1, f2 - 1,", ["tests/test_fused_mi.py"],
     "3-D cubic interior taps start one voxel late along axis 0"),
    ("parallel-runs-reversed", "liegeo/parallel.py",
     "    return first + [r for run in rest for r in run]",
     "    return [r for run in rest for r in run] + first", ["tests/test_parallel.py"],
     "in_parallel puts the pool's results before the calling thread's"),
    # ------------------------------------------------------------ bins, foreground
    ("fused-outside-counted", "liegeo/fused_mi.py",
     "        if inside[p]:\n", "        if True:\n", ["tests/test_fused_mi.py"],
     "the counting loop counts the samples that mapped outside the moving grid"),
    ("finest-bins-ignored", "liegeo/registration/problem.py",
     "bins=self.finest_bins if finest else self.bins,", "bins=self.bins,", REG,
     "the finest level bins like the coarse ones"),
    ("finest-foreground-ignored", "liegeo/registration/problem.py",
     "mask=finest_mask(mask, fixed, self.finest_samples, self.sampling) if finest",
     "mask=mask if finest", REG, "the finest level samples every voxel, background included"),
    ("edges-ignored", "liegeo/registration/sampling.py",
     "    return steeper_part(fixed, narrowed, keep)", "    return narrowed",
     REG + ["tests/test_sampling.py"],
     "finest_samples='edges' samples the whole foreground, flat regions included"),
    ("edges-floor-ignored", "liegeo/registration/sampling.py",
     "EDGE_FLOOR * sample_count(sampling, total))", "0 * sample_count(sampling, total))",
     REG + ["tests/test_sampling.py"],
     "'edges' narrows even where twice the samples exceed the steeper half"),
    # ------------------------------------------------------------ what the tests claim
    ("mi-slab-drops-a-sample", "liegeo/mutual_information.py",
     "        j, inside = mi.moving_indices(matrix, part)\n",
     "        j, inside = mi.moving_indices(\n"
     "            matrix, part := slice(part.start + (part.start > 0), part.stop))\n", MI,
     "every slab but the first loses its first sample (the numpy backend's histogram)"),
    ("bootstrap-last-index", "liegeo/reproduce/stats.py",
     "integers(0, n, size=(n_boot, n))", "integers(0, max(n - 1, 1), size=(n_boot, n))",
     ["tests/test_reproduce_stats.py"],
     "the bootstrap draws trials 0 … n−2: the last trial is never resampled"),
    ("ras-one-sided", "liegeo/cli_register.py",
     "(RAS_TO_LPS @ world @ RAS_TO_LPS).tolist()", "(RAS_TO_LPS @ world).tolist()",
     ["tests/test_cli_register.py"],
     "transform.json's RAS matrix converts the world map on one side only"),
]

#: The same bugs where the code is written another way (or lives in another file):
#: ``id → [(file, original, mutated), ...]``. The runner uses the first of the
#: mutant's own snippet and these that occurs exactly once.
_KR = "liegeo/groups/_kernels_rotations.py"
_KG = "liegeo/groups/_kernels_rigid.py"
_KL = "liegeo/groups/_kernels_special_linear.py"
_N = "liegeo/nelder_mead.py"
VARIANTS = {
    "nm-expand-alpha": [(_N, "np.array([-a, -(a * g), -(a * b), b])",
                         "np.array([-a, -g, -(a * b), b])")],
    "nm-outside-contraction-alpha": [(_N, "np.array([-a, -(a * g), -(a * b), b])",
                                      "np.array([-a, -(a * g), -b, b])")],
    "nm-inside-contraction-alpha": [(_N, "np.array([-a, -(a * g), -(a * b), b])",
                                     "np.array([-a, -(a * g), -(a * b), a * b])")],
    "nm-shrink-dropped": [(_N, "g.exp_at(X[0], run.o.delta * g.log_at(X[0], X[1:]))",
                           "g.exp_at(X[0], g.log_at(X[0], X[1:]))")],
    "nm-outside-accept-strict": [(_N, "if f_oc <= f_r:", "if f_oc < f_r:")],
    "nm-expand-accept-tie": [(_N, "if f_e < f_r:", "if f_e <= f_r:")],
    "nm-reflect-accept-tie": [(_N, "elif f_r < f_n:", "elif f_r <= f_n:")],
    "nm-inside-accept-tie": [(_N, "if f_ic < f_w:", "if f_ic <= f_w:")],
    "nm-centroid-all-vertices": [(_N, "c = g.mean(X[:-1])", "c = g.mean(X)")],
    "so3-log-sign-branch-one": [(_KR, "x, y, z, s = (-c for c in q) if q[3] < 0.0 else q",
                                 "x, y, z, s = q"),
                                # the compiled kernel: one element's formula for every batch
                                (_KR, "    if s < 0.0:\n        x, y, z, s = -x, -y, -z, -s\n",
                                 "")],
    "so3-log-sign-branch-many": [(_KR, "q = np.where(q[..., 3:] < 0.0, -q, q)",
                                  "q = np.where(q[..., 3:] > 0.0, -q, q)"),
                                 (_KR, "    if s < 0.0:\n        x, y, z, s = -x, -y, -z, -s\n",
                                  "    if s > 0.0:\n        x, y, z, s = -x, -y, -z, -s\n")],
    "so2-log-half-turn": [(_KR, "np.arctan2(0.5 * (R[..., 1, 0] - R[..., 0, 1]) + 0.0,",
                           "np.arctan2(0.5 * (R[..., 1, 0] - R[..., 0, 1]),")],
    "se2-vinv-sign": [(_KG, "[..., None] * p - h[..., None] * Jp",
                       "[..., None] * p + h[..., None] * Jp")],
    "sl2-exp-series-coefficient": [(_KL, "1.0 + d * (1 / 2 + d * (1 / 24 + d / 720))",
                                    "1.0 + d * (1 / 2 + d * (1 / 12 + d / 720))"),
                                   (_KL, "1.0 + d * (1.0 / 2.0 + d * (1.0 / 24.0 + d / 720.0))",
                                    "1.0 + d * (1.0 / 2.0 + d * (1.0 / 12.0 + d / 720.0))")],
    "register-init-not-scaled": [("liegeo/registration/problem.py",
                                  "m = _scale(d, 1.0 / self.L) @ m @ self.S", "m = m")],
    "dicom-row-col-swapped": [("liegeo/io.py", 'return array, {"spacing": (row, col)}',
                               'return array, {"spacing": (col, row)}')],
    "warp-inside-open-upper": [("liegeo/warp.py", "(j <= upper + EDGE_TOL)", "(j < upper)")],
    "to-matrix-order": [("liegeo/warp.py", "        out = out @ m\n", "        out = m @ out\n")],
}
