"""Human-Head: the explainer's head pose from its markers by a rigid-body fit.

The head carries N markers (8 in the scenarios) whose places in the head frame (the
*layout*) are known. A frame of observed marker positions is fitted by the Kabsch
method: the rotation R and translation t minimising sum_i |R p_i + t - q_i|^2 over the
valid markers, with R a proper rotation (det = +1). The head's position is t (the origin
of the layout's frame) and its line of sight is R's first column.

Three entry points share the method:

- `fit_poses` fits a stack of frames at once (np.linalg.svd works on stacks): the
  evaluation fits whole marker logs with it.
- `fit_pose` fits one frame.
- `HeadTracker` (``headtracker.py``) fits a stream of frames one at a time in the native
  core (the fit Human-Head steps with), and keeps the last pose when a frame gives none.

`PoseHistory` (``posehistory.py``) is the process's memory of the poses.
"""


from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from actors.gaze._arrays import (
    BoolArray,
    FloatArray,
    IntArray,
    as_bool,
    as_float,
    finite_rows,
)
from actors.gaze.errors import require


@dataclass(frozen=True, slots=True)
class HeadFitParams:
    """How a head pose is fitted to its markers."""

    min_markers: int = 3
    """Fewest valid markers a fit needs: three non-collinear points fix a rigid body."""
    min_spread: float = 0.005
    """m: RMS distance the valid layout markers keep off their best line (else roll is free)."""
    reject_outlier: bool = True
    """Refit without one marker when some marker's residual exceeds `outlier_threshold`."""
    outlier_threshold: float = 0.02
    """m: residual that flags an outlier [choice: ~10x a motion-capture marker's noise, well
    under the head's marker spacing, so a swapped or reflected marker is caught]."""

    max_rms: float = float("inf")
    """m: a fit whose RMS residual exceeds this gives no pose [choice: off by default, so noisy
    markers degrade the pose gracefully instead of freezing it; set it to drop gross misfits]."""

    def __post_init__(self) -> None:
        require(self.max_rms > 0.0, "HeadFitParams", "max_rms", "> 0", self.max_rms)
        require(self.min_markers >= 3, "HeadFitParams", "min_markers", ">= 3", self.min_markers)
        require(self.min_spread >= 0.0, "HeadFitParams", "min_spread", ">= 0", self.min_spread)
        require(
            self.outlier_threshold > 0.0,
            "HeadFitParams",
            "outlier_threshold",
            "> 0",
            self.outlier_threshold,
        )


@dataclass(frozen=True, slots=True, eq=False)
class FittedPose:
    """A head pose at one time: position (3,) and rotation (3, 3), columns = x fwd, y left, z up."""

    time: float
    position: FloatArray
    rotation: FloatArray

    @property
    def direction(self) -> FloatArray:
        """The line of sight: the head's x axis in the world frame."""
        return self.rotation[:, 0]


@dataclass(frozen=True, slots=True, eq=False)
class PoseFit:
    """One frame's fit: the pose (None when the frame gives none) and how good it is."""

    pose: FittedPose | None
    rms: float
    """m: RMS residual over the markers used (NaN when no pose)."""
    n_used: int
    """How many markers the fit used."""
    rejected: int
    """Index of the marker dropped as an outlier, -1 if none."""


@dataclass(frozen=True, slots=True, eq=False)
class PoseFits:
    """A stack of F fits; rows without a pose hold NaN and ok = False."""

    positions: FloatArray
    rotations: FloatArray
    ok: BoolArray
    rms: FloatArray
    n_used: IntArray
    rejected: IntArray

    @property
    def directions(self) -> FloatArray:
        """(F, 3) lines of sight."""
        return self.rotations[:, :, 0]

    def __len__(self) -> int:
        return int(self.ok.shape[0])

    def held(self) -> PoseFits:
        """Frames without a pose take the last earlier pose (as the tracker does); `ok` then
        marks frames that have any pose, i.e. every frame from the first fitted one on."""
        idx = np.where(self.ok, np.arange(len(self)), -1)
        last = np.maximum.accumulate(idx)
        has = last >= 0
        src = np.where(has, last, 0)
        return PoseFits(
            positions=np.where(has[:, None], self.positions[src], np.nan),
            rotations=np.where(has[:, None, None], self.rotations[src], np.nan),
            ok=has,
            rms=np.where(has, self.rms[src], np.nan),
            n_used=np.where(has, self.n_used[src], 0),
            rejected=np.where(has, self.rejected[src], -1),
        )


def fit_poses(
    layout: Any, observed: Any, valid: Any = None, params: HeadFitParams | None = None
) -> PoseFits:
    """Fit F frames at once: layout (N, 3) in the head frame, observed (F, N, 3) in the world,
    valid (F, N) or None. Non-finite observations count as missing."""
    p = params or HeadFitParams()
    lay = as_float(layout, (None, 3), "layout")
    n = lay.shape[0]
    obs = as_float(observed, (None, n, 3), "observed")
    mask = finite_rows(obs)
    if valid is not None:
        mask &= as_bool(valid, (obs.shape[0], n), "valid")
    fits = _kabsch(lay, np.where(mask[:, :, None], obs, 0.0), mask, p)
    if p.reject_outlier:
        fits = _reject_one_outlier(lay, obs, mask, fits, p)
    if np.isfinite(p.max_rms):
        fits = _drop_misfits(fits, p.max_rms)
    return fits


def _drop_misfits(fits: PoseFits, max_rms: float) -> PoseFits:
    bad = fits.ok & (fits.rms > max_rms)
    if not bad.any():
        return fits
    return PoseFits(
        positions=np.where(bad[:, None], np.nan, fits.positions),
        rotations=np.where(bad[:, None, None], np.nan, fits.rotations),
        ok=fits.ok & ~bad,
        rms=fits.rms,
        n_used=fits.n_used,
        rejected=fits.rejected,
    )


def fit_pose(
    layout: Any,
    observed: Any,
    valid: Any = None,
    now: float = 0.0,
    params: HeadFitParams | None = None,
) -> PoseFit:
    """Fit one frame: observed (N, 3), valid (N,) or None."""
    obs = as_float(observed, (None, 3), "observed")
    vmask = None if valid is None else as_bool(valid, (obs.shape[0],), "valid")[None]
    fits = fit_poses(layout, obs[None], vmask, params)
    return _row(fits, 0, now)


def _row(fits: PoseFits, i: int, now: float) -> PoseFit:
    pose = None
    if fits.ok[i]:
        pose = FittedPose(now, fits.positions[i].copy(), fits.rotations[i].copy())
    return PoseFit(pose, float(fits.rms[i]), int(fits.n_used[i]), int(fits.rejected[i]))


def _kabsch(lay: FloatArray, obs: FloatArray, mask: BoolArray, p: HeadFitParams) -> PoseFits:
    """The weighted Kabsch fit over a stack; `obs` is already zero where `mask` is False."""
    w = mask.astype(np.float64)
    count = w.sum(axis=1)
    nz = np.maximum(count, 1.0)[:, None]
    p_bar = (w @ lay) / nz
    q_bar = (w[:, None, :] @ obs)[:, 0] / nz
    pc = (lay[None] - p_bar[:, None]) * w[:, :, None]
    qc = obs - q_bar[:, None]
    h = pc.transpose(0, 2, 1) @ qc
    u, _, vt = np.linalg.svd(h)
    v = vt.transpose(0, 2, 1)
    # A reflection (det = -1) fits mirrored data; flipping the least axis makes it proper.
    v[:, :, 2] *= np.sign(np.linalg.det(v @ u.transpose(0, 2, 1)))[:, None]
    rot = v @ u.transpose(0, 2, 1)
    pos = q_bar - np.einsum("fij,fj->fi", rot, p_bar)
    resid = np.linalg.norm(lay @ rot.transpose(0, 2, 1) + pos[:, None] - obs, axis=2) * w
    rms = np.sqrt((resid**2).sum(axis=1) / nz[:, 0])
    ok = (count >= p.min_markers) & _spread_ok(lay, mask, p)
    nan3 = np.where(ok[:, None], pos, np.nan)
    return PoseFits(
        positions=nan3,
        rotations=np.where(ok[:, None, None], rot, np.nan),
        ok=ok,
        rms=np.where(ok, rms, np.nan),
        n_used=count.astype(np.int64),
        rejected=np.full(ok.shape, -1, dtype=np.int64),
    )


def _spread_ok(lay: FloatArray, mask: BoolArray, p: HeadFitParams) -> BoolArray:
    """Per frame, whether the valid markers spread off a line; computed once per distinct
    mask (a log has few) rather than once per frame."""
    n = lay.shape[0]
    if n <= 62:  # one integer code per mask: a 1-D unique is much cheaper than a row unique
        codes = mask.astype(np.int64) @ (np.int64(1) << np.arange(n, dtype=np.int64))
        uniq_codes, inverse = np.unique(codes, return_inverse=True)
        masks = ((uniq_codes[:, None] >> np.arange(n)) & 1).astype(np.bool_)
    else:
        masks, inverse = np.unique(mask, axis=0, return_inverse=True)
    w = masks.astype(np.float64)
    nz = np.maximum(w.sum(axis=1), 1.0)
    pc = (lay[None] - ((w @ lay) / nz[:, None])[:, None]) * w[:, :, None]
    return (spread(pc, nz) >= p.min_spread)[inverse.reshape(-1)]


def spread(pc: FloatArray, nz: FloatArray) -> FloatArray:
    """RMS distance of the valid layout markers from their best line (0 when collinear)."""
    scatter = pc.transpose(0, 2, 1) @ pc
    lam = np.linalg.eigvalsh(scatter)
    spread: FloatArray = np.sqrt(np.maximum(lam[:, 1], 0.0) / nz)
    return spread


def _reject_one_outlier(
    lay: FloatArray, obs: FloatArray, mask: BoolArray, fits: PoseFits, p: HeadFitParams
) -> PoseFits:
    """Where a marker's residual is too large, refit leaving each marker out in turn and keep
    the candidate with the least RMS. One bad marker drags the full fit, so the worst
    residual need not be the outlier: trying all N leave-one-out fits finds it."""
    resid = _residuals(lay, obs, mask, fits)
    flagged = np.flatnonzero(
        fits.ok
        & (resid.max(axis=1, initial=0.0) > p.outlier_threshold)
        & (mask.sum(axis=1) > p.min_markers)
    )
    if flagged.size == 0:
        return fits
    n = lay.shape[0]
    cand_mask = (mask[flagged][:, None, :] & ~np.eye(n, dtype=np.bool_)[None]).reshape(-1, n)
    cand_obs = np.repeat(obs[flagged], n, axis=0)
    cand = _kabsch(lay, np.where(cand_mask[:, :, None], cand_obs, 0.0), cand_mask, p)
    # A candidate dropping an already-missing marker is the full fit again: not a rejection.
    dropped_valid = mask[flagged].reshape(-1)
    score = np.where(cand.ok & dropped_valid, cand.rms, np.inf).reshape(-1, n)
    best = np.argmin(score, axis=1)
    better = np.isfinite(score[np.arange(flagged.size), best])
    rows, pick = flagged[better], (np.arange(flagged.size) * n + best)[better]
    out = {f.name: getattr(fits, f.name).copy() for f in fields(fits)}
    for name in ("positions", "rotations", "ok", "rms", "n_used"):
        out[name][rows] = getattr(cand, name)[pick]
    out["rejected"][rows] = best[better]
    return PoseFits(**out)


def _residuals(lay: FloatArray, obs: FloatArray, mask: BoolArray, fits: PoseFits) -> FloatArray:
    pred = lay @ fits.rotations.transpose(0, 2, 1) + fits.positions[:, None]
    with np.errstate(invalid="ignore"):
        r = np.linalg.norm(pred - np.where(mask[:, :, None], obs, 0.0), axis=2)
    return np.where(mask & fits.ok[:, None], r, 0.0)
