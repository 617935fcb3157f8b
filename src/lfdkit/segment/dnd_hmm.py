"""An HMM over segments with DND-mixture emissions across task spaces (Manschitz et al. 2020,
Sec. 2.2-2.3), with BIC model selection and movement-primitive extraction.

Each demonstration is first cut by :class:`lfdkit.segment.zvc.ZVC`; the HMM's observations are
its segments, in order. State ``k`` emits a segment ``i`` by a mixture over the candidate
frames ``f`` (the task spaces) of Directional Normal Distributions::

    log p(seg_i | k) = logsumexp_f [log pi_kf + sum_{j in seg_i} log DND(x_ij^f, v_ij^f; th_kf)]

where ``x_ij^f`` is the entity's signal in frame ``f`` at ``m`` points evenly spread over the
segment's motion and its final rest (position and force / 40 for the position entity, the
gripper for the hand). A rest before the motion or inside it (a pause the ZVC joined, a short
rest merged in) is left out: the DND reads a point at rest as lying at its attractor, and the
light bulb's wrist, which paused 0.4 s halfway through some of its turns back, took a second
orientation primitive for those turns (K 4, label accuracy 0.82; without the pauses' points
K 3, 0.97). Baum-Welch
runs in log space over all demos (a list of variable-length segment sequences). The M-step fits
each ``DND_kf`` to *all* of state ``k``'s segments (weights ``gamma_ik``) and sets the frame
weights ``pi_kf`` to the state's mean frame posterior ``rho_ikf``. Fitting a component only to
the segments its frame explains best (weights ``gamma_ik * rho_ikf``) would let one state hold
several primitives, one per frame, and BIC could no longer count primitives; with shared
weights a state is one primitive whose frame is uncertain, which is the paper's reading. The
number of states is chosen by BIC over ``k_range``::

    BIC(K) = -2 log L + n_params(K) log(n_points)

A frame that moved with the hand during a segment (the hand travelled more than 3 cm, or
0.1 rad, in the world but less than a fifth of that in the frame: a grasped object) cannot hold
that segment's attractor and is excluded from its mixture; otherwise a carried box would
"explain" the carrying motion perfectly, the hand being at rest in its frame.

MP extraction (Sec. 2.3): a state's frame is its largest mixture weight (the weight is the
confidence), its target the mean of that DND (``end_mean``, ``end_quat``: where its segments
ended in that frame, kept beside it), and each axis is force-controlled when the target
force exceeds ``force_threshold`` (2.5 N) while the assigned segments' mean speed along that
axis of the state's frame, over each segment's final rest (after its last motion, where a force
axis presses while it holds still), is below ``velocity_threshold``; otherwise
position-controlled; the force target is the mean force over those rests' samples that
press (:func:`_pressing_mean`). (Over the whole
segment a push that first slides the object could never be force-controlled. The paper's
1e-3 m/s lies below the velocity estimate's noise at rest on the simulated teacher's demos,
3-9 mm/s: the default is 1e-2 m/s, half the ZVC's rest threshold.)

In a cylindrical frame the position's angle is read as arc length, ``r theta`` (m), like
``r`` and ``h``: in radians a turn of 90 degrees about the box-flip edge spread as widely as
1.6 m would, and the frame that holds the turn lost to a Cartesian one; the targets are turned
back into ``(r, theta, h)``.

The orientation entity uses the same machinery with the rotation relative to each frame,
expressed as a rotation vector about a reference rotation per frame (the chordal mean of the
demonstrations' orientations in it, so that no segment crosses the 180-degree cut of rotation
vectors), fitted with the Euclidean DND; ``goal_quat`` is the target as a quaternion in the
frame. The 9-vector model of :class:`~lfdkit.segment.dnd.DirectionalNormalRotation` is the
exact orientation DND; it is not yet used inside the HMM.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.special import logsumexp
from sklearn.cluster import KMeans

from lfdkit.data.demonstration import Demonstration
from lfdkit.data.segment import Segment
from lfdkit.data.taskspace import project
from lfdkit.errors import LfdkitError
from lfdkit.segment.base import Segmenter, register_segmenter
from lfdkit.segment.dnd import DirectionalNormal
from lfdkit.segment.zvc import ZVC, hann_smooth, tare_wrench

__all__ = ["DNDHMM", "forward_backward"]

ATTACHED = 1e3
"""How far (in log-likelihood) a segment's term in a frame that moved with the hand lies below
its worst term in any other frame and state: a segment a state explains in such a frame is
less likely there than anywhere else, whatever the other states' fits (a fixed floor such as
-1e4 is not: a tight state's log-likelihood of a segment that does not fit it reaches -1e5).
It stays finite, so that scoring frames with a small responsibility cannot outweigh the
evidence."""


def forward_backward(log_start: np.ndarray, log_trans: np.ndarray, log_emit: np.ndarray
                     ) -> tuple[float, np.ndarray, np.ndarray]:
    """Log-space forward-backward for one sequence.

    Parameters: ``log_start (K,)``, ``log_trans (K, K)``, ``log_emit (n, K)``.
    Returns the log-likelihood, the state posteriors ``(n, K)`` and the expected transition
    counts ``(K, K)``.
    """
    n, k = log_emit.shape
    alpha = np.empty((n, k))
    alpha[0] = log_start + log_emit[0]
    for i in range(1, n):
        alpha[i] = logsumexp(alpha[i - 1][:, None] + log_trans, axis=0) + log_emit[i]
    ll = float(logsumexp(alpha[-1]))
    beta = np.zeros((n, k))
    for i in range(n - 2, -1, -1):
        beta[i] = logsumexp(log_trans + log_emit[i + 1] + beta[i + 1], axis=1)
    gamma = np.exp(alpha + beta - ll)
    xi = np.zeros((k, k))
    for i in range(n - 1):
        xi += np.exp(alpha[i][:, None] + log_trans + log_emit[i + 1] + beta[i + 1] - ll)
    return ll, gamma, xi


def viterbi(log_start: np.ndarray, log_trans: np.ndarray, log_emit: np.ndarray) -> np.ndarray:
    """Most likely state sequence ``(n,)``."""
    n, k = log_emit.shape
    delta = log_start + log_emit[0]
    back = np.zeros((n, k), dtype=int)
    for i in range(1, n):
        scores = delta[:, None] + log_trans
        back[i] = np.argmax(scores, axis=0)
        delta = scores[back[i], np.arange(k)] + log_emit[i]
    path = np.empty(n, dtype=int)
    path[-1] = int(np.argmax(delta))
    for i in range(n - 1, 0, -1):
        path[i - 1] = back[i, path[i]]
    return path


@dataclass
class _Obs:
    """One segment's points in every frame: ``x[f] (m, d)``, ``v[f] (m, d)``."""

    demo: int
    start: int
    end: int
    x: list[np.ndarray]
    v: list[np.ndarray]
    speed: np.ndarray  # (F, 3) mean absolute velocity per axis of each frame at the final rest
    attached: np.ndarray | None = None  # (F,) frames that moved with the hand in this segment
    rest_force: np.ndarray | None = None  # (F, 3) mean force (N) in each frame at the final rest
    press_force: np.ndarray | None = None  # (F, 3) the same over the samples that press


def _pressing_mean(f: np.ndarray, threshold: float) -> np.ndarray:
    """Per axis, the mean of ``f (n, 3)`` over the samples whose magnitude exceeds
    ``threshold`` on that axis (the plain mean where none does): the force a rest held while
    it pressed. A press's final rest also holds the grasp that began it and, where the object
    gave, the moment after; over all of it the light bulb's 6 N pull averaged 4.3 N, and a
    replay pulling that hard reads as a bulb that gave."""
    out = f.mean(axis=0)
    for a in range(f.shape[1]):
        on = np.abs(f[:, a]) > threshold
        if on.any():
            out[a] = f[on, a].mean()
    return out


def _best_of_restarts(job: tuple) -> dict:
    """The best of ``n_restarts`` Baum-Welch runs for one K (a module function: picklable)."""
    model, k, seed = job
    rng = np.random.default_rng(seed)
    fits = [model._fit_k(model._seqs, k, rng, first=r == 0) for r in range(model.n_restarts)]
    return max(fits, key=lambda r: r["ll"])


def _frame_clusters(obs: list[_Obs], k: int) -> np.ndarray:
    """``k`` clusters of segments (labels ``(n,)``) by where they end, compared in the frame
    in which two segments' ends lie closest (a frame attached to the hand does not count):
    two approaches of one box end together in the box's frame however far apart they are in
    the others, and k-means on the ends in all frames at once lets the frames that vary most
    decide. The ends are the whole signal, the position entity's scaled force included: a
    press ends where the approach before it did, and compared on the position alone the two
    began as one cluster (the light bulb's unscrew and the descent onto the bulb, which
    Baum-Welch then never told apart: log-likelihood 31525 against 31946 from the ground
    truth's labels)."""
    from sklearn.cluster import AgglomerativeClustering

    ends = np.stack([np.stack([x[-1] for x in o.x]) for o in obs])           # (n, F, d)
    d = np.linalg.norm(ends[:, None] - ends[None], axis=3)                  # (n, n, F)
    for i, o in enumerate(obs):
        if o.attached is not None and o.attached.any():
            d[i, :, o.attached] = np.inf
            d[:, i, o.attached] = np.inf
    dist = d.min(axis=2)
    dist[~np.isfinite(dist)] = 1e3
    np.fill_diagonal(dist, 0.0)
    return AgglomerativeClustering(n_clusters=k, metric="precomputed",
                                   linkage="average").fit(dist).labels_


@register_segmenter("dnd")
class DNDHMM(Segmenter):
    """HMM over ZVC segments with DND-mixture emissions over frames (module docstring).

    Parameters
    ----------
    entity : "position", "orientation" or "hand".
    arm : the arm (default: the demos' first arm).
    n_states : an int, or "auto" for BIC over ``k_range``.
    k_range : (lowest, highest) K tried when ``n_states="auto"``.
    frames : candidate frames (default: every frame of the first demo; the hand uses "world").
    points_per_segment : ``m``, points per segment in the emission.
    n_restarts, max_iter, tol : Baum-Welch restarts (best kept), iterations, tolerance.
    force_scale : force multiplier in the position signal (1/40: 4 N ~ 10 cm).
    force_threshold, velocity_threshold : MP extraction (N, m/s).
    zvc_params : keyword parameters of the :class:`~lfdkit.segment.zvc.ZVC` pre-segmentation.
    frame_mode : "hard" (each state scores its segments in the one frame that explains them
        best, the frame its primitive runs in) or "mixture" (the paper's per-segment mixture
        over frames); see the module docstring.
    shared_states : after BIC has chosen K, drop the states only one demonstration uses and
        refit from the rest (:meth:`_share`; with two demonstrations or more).
    n_jobs : processes that fit the values of K in parallel (same results for any number).
    random_state : seed of the initialisation.
    """

    def __init__(self, *, entity: str = "position", arm: str | None = None,
                 n_states: int | str = "auto", k_range: tuple[int, int] = (1, 15),
                 frames: Sequence[str] | None = None, points_per_segment: int = 25,
                 n_restarts: int = 4, max_iter: int = 60, tol: float = 1e-4,
                 force_scale: float = 1 / 40, force_threshold: float = 1.5,
                 velocity_threshold: float = 1e-2, zvc_params: dict | None = None,
                 frame_mode: str = "hard", shared_states: bool = True, n_jobs: int = 1,
                 random_state: int | None = 0) -> None:
        self.entity = entity
        self.arm = arm
        self.n_states = n_states
        self.k_range = k_range
        self.frames = frames
        self.points_per_segment = points_per_segment
        self.n_restarts = n_restarts
        self.max_iter = max_iter
        self.tol = tol
        self.force_scale = force_scale
        self.force_threshold = force_threshold
        self.velocity_threshold = velocity_threshold
        self.zvc_params = zvc_params
        self.frame_mode = frame_mode
        self.shared_states = shared_states
        self.n_jobs = n_jobs
        self.random_state = random_state

    # ------------------------------------------------------------ observations
    def _signals(self, demo: Demonstration, arm: str, frames: list[str]
                 ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        t = demo.t
        if self.entity == "hand":
            g = demo.channel(f"gripper/{arm}")
            return [g], [np.gradient(g, t, axis=0)]
        ts = project(tare_wrench(demo), frames)
        xs, vs = [], []
        dt = float(np.median(np.diff(t)))
        for f in frames:
            if self.entity == "position":
                w = ts.wrench.get(arm, {}).get(f)
                force = np.zeros((len(t), 3)) if w is None else hann_smooth(
                    w[:, :3], int(round(0.5 / dt)))
                x = np.concatenate([ts.position[arm][f], self.force_scale * force], axis=1)
                if f in ts.cylindrical:
                    x[:, 1] *= x[:, 0]            # the angle as arc length (module docstring)
                v = np.gradient(hann_smooth(x, max(3, int(round(0.1 / dt)))), t, axis=0)
            elif self.entity == "orientation":
                # rotation vectors about a reference rotation per frame (the chordal mean of
                # the demos' orientations in it): rotation vectors about the identity jump
                # where the rotation passes 180 degrees, as a gripper pointing down does
                r = Rotation.from_quat(ts.orientation[arm][f], scalar_first=True)
                ref = self.orientation_ref_[f]
                x = (ref.inv() * r).as_rotvec()
                v = np.gradient(hann_smooth(x, max(3, int(round(0.1 / dt)))), t, axis=0)
            else:
                raise LfdkitError(f"unknown entity {self.entity!r}; use position, "
                                  "orientation or hand")
            xs.append(x)
            vs.append(v)
        return xs, vs

    def _observations(self, demos: Sequence[Demonstration]) -> list[list[_Obs]]:
        zvc = ZVC(entities=(self.entity,), **(self.zvc_params or {})).fit(demos)
        # below the ZVC's rest threshold a velocity is noise: the DND treats it as rest
        self.min_speed_ = zvc.thresholds_[self.entity]
        seqs = []
        world = self.frames_.index("world") if "world" in self.frames_ else None
        min_path = {"position": 0.03, "orientation": 0.1}.get(self.entity)

        def steps(x: np.ndarray) -> np.ndarray:
            return np.linalg.norm(np.diff(x[:, :3], axis=0), axis=1)

        for di, demo in enumerate(demos):
            xs, vs = self._signals(demo, self.arm_, self.frames_)
            bounds = zvc.boundaries(demo, self.arm_).get(self.entity, [])
            edges = [0, *bounds, len(demo)]
            seq = []
            speed = np.linalg.norm(vs[0][:, :3], axis=1)
            for a, b in zip(edges[:-1], edges[1:], strict=True):
                # the points: the motion and its final rest. A rest *before* the motion, or
                # *inside* it (a pause the ZVC joined, a short rest merged in), is not at
                # this primitive's attractor, yet the DND reads a point at rest as lying there
                moving = np.flatnonzero(speed[a:b] > zvc.thresholds_[self.entity])
                settled = a + int(moving[-1]) + 1 if moving.size else a  # the final rest
                if moving.size:
                    pts = np.r_[a + moving, np.arange(settled, b)]
                    idx = np.unique(pts[np.linspace(0, len(pts) - 1, self.points_per_segment)
                                        .round().astype(int)])
                else:
                    idx = np.unique(np.linspace(a, b - 1, self.points_per_segment).round()
                                    .astype(int))
                attached = None
                if world is not None and min_path is not None and b - a > 1:
                    # an attractor cannot sit in a frame that moves with the hand (a grasped
                    # object): there the hand hardly moves while it moves in the world. Only
                    # the steps in which the hand moves count: an object released at the end
                    # of the segment may fall while the hand rests
                    ws = steps(xs[world][a:b])
                    on = ws > zvc.thresholds_[self.entity] * float(np.median(np.diff(demo.t)))
                    wl = float(ws[on].sum())
                    attached = np.array([j != world and wl > min_path
                                         and float(steps(xs[j][a:b])[on].sum()) < 0.2 * wl
                                         for j in range(len(xs))])
                # the final rest (after the last motion; at least the last tenth): where a
                # force-controlled axis holds still while it presses
                rest = min(settled, b - max(1, (b - a) // 10))
                rest_force = press_force = None
                if self.entity == "position":
                    held = [x[rest:b, 3:6] / self.force_scale for x in xs]
                    rest_force = np.stack([f.mean(axis=0) for f in held])
                    press_force = np.stack([_pressing_mean(f, self.force_threshold)
                                            for f in held])
                seq.append(_Obs(di, a, b, [x[idx] for x in xs], [v[idx] for v in vs],
                                np.stack([np.abs(v[rest:b, :3]).mean(axis=0) for v in vs]),
                                attached, rest_force, press_force))
            seqs.append(seq)
        return seqs

    # ------------------------------------------------------------------- EM
    def _emissions(self, obs: list[_Obs], dnds, log_pi) -> tuple[np.ndarray, np.ndarray]:
        """``log p(seg_i | k)`` ``(n, K)`` and the per-frame terms ``(n, K, F)``."""
        per = self._frame_terms(obs, dnds) + log_pi[None]
        return logsumexp(per, axis=2), per

    def _frame_terms(self, obs: list[_Obs], dnds) -> np.ndarray:
        """``sum_j log DND(x_ij^f, v_ij^f; th_kf)`` ``(n, K, F)``; :data:`ATTACHED` below
        the segment's worst term where the frame moved with the hand during the segment."""
        n, k, f = len(obs), len(dnds), len(self.frames_)
        per = np.empty((n, k, f))
        x = [np.concatenate([o.x[j] for o in obs]) for j in range(f)]
        v = [np.concatenate([o.v[j] for o in obs]) for j in range(f)]
        owner = np.concatenate([np.full(len(o.x[0]), i) for i, o in enumerate(obs)])
        for s in range(k):
            for j in range(f):
                lp = dnds[s][j].logpdf(x[j], v[j])
                per[:, s, j] = np.bincount(owner, weights=lp, minlength=n)
        for i, o in enumerate(obs):
            if o.attached is not None and o.attached.any():
                floor = min(0.0, float(per[i][:, ~o.attached].min()))
                per[i, :, o.attached] = floor - ATTACHED
        return per

    def _frame_weights(self, resp: np.ndarray, rho: np.ndarray, terms: np.ndarray
                       ) -> np.ndarray:
        """``log pi_kf (K, F)``: the states' frame weights (module docstring)."""
        if self.frame_mode == "hard":
            score = np.einsum("nk,nkf->kf", resp, terms)
            best = np.argmax(score, axis=1)
            out = np.full(score.shape, -np.inf)   # a state emits in its frame only
            out[np.arange(len(best)), best] = 0.0
            return out
        mass = np.einsum("nk,nkf->kf", resp, rho) + 1e-9
        return np.log(mass / mass.sum(axis=1, keepdims=True))

    def _fit_k(self, seqs: list[list[_Obs]], k: int, rng: np.random.Generator,
               first: bool = False, init_labels: np.ndarray | None = None):
        flat = [o for s in seqs for o in s]
        n, f = len(flat), len(self.frames_)
        # initialise: k-means on segment end points in every frame (or the labels given)
        feats = np.concatenate([np.stack([o.x[j][-1] for o in flat]) for j in range(f)], 1)
        n_distinct = len(np.unique(np.round(feats, 4), axis=0))
        seed = int(rng.integers(2**31))
        if init_labels is not None:
            labels = np.asarray(init_labels)
        elif first and k > 1 and n_distinct > k:
            labels = _frame_clusters(flat, k)
        else:
            labels = KMeans(n_clusters=max(1, min(k, n_distinct)), n_init=3,
                            random_state=seed).fit(feats).labels_
        resp = np.full((n, k), 1e-3)
        resp[np.arange(n), labels] = 1.0
        resp /= resp.sum(1, keepdims=True)
        rho = np.full((n, k, f), 1.0 / f)
        start = np.full(k, 1.0 / k)
        trans = np.full((k, k), 1.0 / k)
        prev_ll = -np.inf
        ll = -np.inf
        prev = None
        X = [np.concatenate([o.x[j] for o in flat]) for j in range(f)]
        V = [np.concatenate([o.v[j] for o in flat]) for j in range(f)]
        owner = np.concatenate([np.full(len(o.x[0]), i) for i, o in enumerate(flat)])
        for _ in range(self.max_iter):
            # M-step
            dnds = []
            for s in range(k):
                row = []
                for j in range(f):
                    # every frame's DND sees all of the state's segments (weights gamma_ik,
                    # not gamma_ik * rho_ikf): see the module docstring
                    w = resp[owner, s]
                    if w.sum() < 1e-6:
                        w = np.ones_like(w)
                    dnd = DirectionalNormal(max_iter=15 if prev is None else 3,
                                            tol=1e-4 if prev is None else None,
                                            reg_covar=1e-4, min_speed=self.min_speed_)
                    if prev is None:
                        row.append(dnd.fit(X[j], V[j], w))
                    else:  # warm start from the last M-step: a few EM steps suffice
                        row.append(dnd.fit(X[j], V[j], w, init_mean=prev[s][j].mean_,
                                           init_cov=prev[s][j].covariance_))
                dnds.append(row)
            prev = dnds
            log_start = np.log(start + 1e-12)
            log_trans = np.log(trans + 1e-12)
            # E-step
            terms = self._frame_terms(flat, dnds)
            log_pi = self._frame_weights(resp, rho, terms)
            per = terms + log_pi[None]
            log_emit = logsumexp(per, axis=2)
            ll, pos = 0.0, 0
            new_start = np.zeros(k)
            xi = np.zeros((k, k))
            for seq in seqs:
                m = len(seq)
                lls, g, x = forward_backward(log_start, log_trans, log_emit[pos:pos + m])
                ll += lls
                resp[pos:pos + m] = g
                new_start += g[0]
                xi += x
                pos += m
            rho = np.exp(per - logsumexp(per, axis=2, keepdims=True))
            start = new_start / new_start.sum()
            trans = (xi + 1e-6) / (xi + 1e-6).sum(1, keepdims=True)
            if ll - prev_ll < self.tol * max(1.0, abs(ll)):
                break
            prev_ll = ll
        return {"ll": ll, "dnds": dnds, "log_pi": log_pi, "start": start, "trans": trans}

    def _n_params(self, k: int) -> int:
        f = len(self.frames_)
        d = len(self._seqs[0][0].x[0][0])
        per_dnd = d + d * (d + 1) // 2
        if self.frame_mode == "hard":  # one DND and one frame choice per state
            return (k - 1) + k * (k - 1) + k + k * per_dnd
        return (k - 1) + k * (k - 1) + k * (f - 1) + k * f * per_dnd

    def fit(self, demos: Sequence[Demonstration]) -> DNDHMM:
        demos = list(demos)
        if not demos:
            raise LfdkitError("dnd: no demonstrations to fit")
        self.arm_ = self.arm or demos[0].arms[0]
        if self.entity == "hand":
            self.frames_ = ["world"]
        else:
            self.frames_ = list(self.frames or demos[0].frame_names())
        if self.entity == "orientation":
            self.orientation_ref_ = {}
            for f in self.frames_:
                qs = np.concatenate([project(d, [f]).orientation[self.arm_][f] for d in demos])
                self.orientation_ref_[f] = Rotation.from_quat(qs, scalar_first=True).mean()
        self._seqs = self._observations(demos)
        n_points = sum(len(o.x[0]) for s in self._seqs for o in s)
        ends = np.concatenate([np.stack([o.x[j][-1] for s in self._seqs for o in s])
                               for j in range(len(self.frames_))], axis=1)
        n_distinct = len(np.unique(np.round(ends, 4), axis=0))
        if self.n_states == "auto":
            # more states than distinct segment ends cannot be told apart; and a primitive
            # is something several demos share, so no more states than the longest demo has
            # segments (BIC alone lets each demo of a handful have its own state)
            longest = max(len(s) for s in self._seqs)
            hi = min(self.k_range[1], n_distinct, longest)
            ks = list(range(self.k_range[0], max(self.k_range[0], hi) + 1))
        else:
            ks = [int(self.n_states)]
        self.bic_ = {}
        best = None
        # each K draws from its own child seed, so K values can run in any process
        seeds = np.random.SeedSequence(self.random_state).spawn(len(ks))
        jobs = [(self, k, seed) for k, seed in zip(ks, seeds, strict=True)]
        # (starting processes costs about a second: not worth it for small problems)
        work = n_points * max(ks) * len(self.frames_)
        if self.n_jobs > 1 and len(ks) > 1 and work > 20_000:
            from concurrent.futures import ProcessPoolExecutor
            from multiprocessing import get_context

            with ProcessPoolExecutor(max_workers=self.n_jobs,
                                     mp_context=get_context("spawn")) as pool:
                results = list(pool.map(_best_of_restarts, jobs))
        else:
            results = [_best_of_restarts(job) for job in jobs]
        for k, fit in zip(ks, results, strict=True):
            bic = -2 * fit["ll"] + self._n_params(k) * np.log(n_points)
            self.bic_[k] = float(bic)
            if best is None or bic < best[0]:
                best = (bic, k, fit)
        _, self.n_states_, fit = best
        if self.shared_states and len(demos) > 1:
            self.n_states_, fit = self._share(self.n_states_, fit)
        self.dnds_ = fit["dnds"]
        self.log_pi_ = fit["log_pi"]
        self.startprob_ = fit["start"]
        self.transmat_ = fit["trans"]
        self.loglik_ = fit["ll"]
        self._extract(demos)
        return self

    def _share(self, k: int, fit: dict) -> tuple[int, dict]:
        """Drop the states only one demonstration uses and refit from the others: a primitive
        is what several demonstrations share. A state of one demo's segments is a motion the
        teacher stopped halfway through (the DND explains it by the attractor it was heading
        for), or a place that only one layout had; a skill would run it on every layout."""
        rng = np.random.default_rng(np.random.SeedSequence(self.random_state).spawn(1)[0])
        for _ in range(k):
            labels = [self._viterbi_of(seq, fit) for seq in self._seqs]
            users = [{d for d, lab in enumerate(labels) if s in lab} for s in range(k)]
            lonely = [s for s in range(k) if len(users[s]) == 1]
            if not lonely or len(lonely) == k:
                break
            keep = [s for s in range(k) if s not in lonely]
            trans = fit["trans"][np.ix_(keep, keep)] + 1e-12
            reduced = {"dnds": [fit["dnds"][s] for s in keep],
                       "log_pi": fit["log_pi"][keep],
                       "start": fit["start"][keep] / fit["start"][keep].sum(),
                       "trans": trans / trans.sum(axis=1, keepdims=True)}
            init = np.concatenate([self._viterbi_of(seq, reduced) for seq in self._seqs])
            k, fit = len(keep), self._fit_k(self._seqs, len(keep), rng, init_labels=init)
        return k, fit

    def _viterbi_of(self, seq: list[_Obs], fit: dict) -> np.ndarray:
        log_emit, _ = self._emissions(seq, fit["dnds"], fit["log_pi"])
        return viterbi(np.log(fit["start"] + 1e-12), np.log(fit["trans"] + 1e-12), log_emit)

    # ------------------------------------------------------------ decoding
    def _decode(self, seq: list[_Obs]) -> np.ndarray:
        return self._viterbi_of(seq, {"dnds": self.dnds_, "log_pi": self.log_pi_,
                                      "start": self.startprob_, "trans": self.transmat_})

    def _extract(self, demos: Sequence[Demonstration]) -> None:
        """Frame, confidence, target and control per state (Sec. 2.3)."""
        labels = [self._decode(seq) for seq in self._seqs]
        self.labels_ = labels
        self.mps_ = []
        pi = np.exp(self.log_pi_)
        for s in range(self.n_states_):
            j = int(np.argmax(pi[s]))
            mean = self.dnds_[s][j].mean_.copy()
            assigned = [o for seq, lab in zip(self._seqs, labels, strict=True)
                        for o, lab_i in zip(seq, lab, strict=True) if lab_i == s]
            control: tuple[str, ...] | None = None
            if self.entity == "position":
                mean[3:] /= self.force_scale
                arc = demos[0].frame(self.frames_[j]).cylindrical
                if arc:
                    mean[1] /= max(mean[0], 1e-9)
                speed = (np.mean([o.speed[j] for o in assigned], axis=0) if assigned
                         else np.zeros(3))
                force = (np.mean([o.rest_force[j] for o in assigned], axis=0) if assigned
                         else mean[3:6])
                control = tuple("force" if abs(force[a]) > self.force_threshold
                                and speed[a] < self.velocity_threshold else "position"
                                for a in range(3))
            mp = {"label": f"{self.entity[:3]}{s}", "frame": self.frames_[j],
                  "confidence": float(pi[s, j]), "target": mean.tolist(),
                  "control": control, "n_segments": len(assigned)}
            if self.entity == "position":
                press = np.mean([o.press_force[j] for o in assigned], axis=0) if assigned \
                    else force
                mp["force_target"] = [float(press[a]) if control[a] == "force" else 0.0
                                      for a in range(3)]
            # where the assigned segments ended, in the state's frame: the replay goal
            ends = (np.mean([o.x[j][-1] for o in assigned], axis=0) if assigned
                    else self.dnds_[s][j].mean_.copy())
            if self.entity == "position":
                ends = ends.copy()
                ends[3:] /= self.force_scale
                if arc:
                    ends[1] /= max(ends[0], 1e-9)
            mp["end_mean"] = ends.tolist()
            if self.entity == "orientation":
                ref = self.orientation_ref_[self.frames_[j]]
                mp["goal_quat"] = (ref * Rotation.from_rotvec(mean[:3])).as_quat(
                    scalar_first=True).tolist()
                mp["end_quat"] = (ref * Rotation.from_rotvec(ends[:3])).as_quat(
                    scalar_first=True).tolist()
            self.mps_.append(mp)

    def _segments(self, seq: list[_Obs], lab: np.ndarray) -> list[Segment]:
        out = []
        for o, s in zip(seq, lab, strict=True):
            mp = self.mps_[int(s)]
            out.append(Segment(o.start, o.end, mp["label"], mp["frame"], mp["control"],
                               self.entity, self.arm_, mp["confidence"], tuple(mp["target"])))
        return out

    def segment(self, demo: Demonstration) -> list[Segment]:
        seq = self._observations([demo])[0]
        return self._segments(seq, self._decode(seq))

    def fit_segment(self, demos):
        from lfdkit.segment.base import Segmentation

        demos = list(demos)
        self.fit(demos)
        names = [d.name or f"demo_{i}" for i, d in enumerate(demos)]
        segs = [self._segments(seq, lab) for seq, lab in zip(self._seqs, self.labels_,
                                                                strict=True)]
        return Segmentation(self.name, names, segs, self.info())

    def info(self) -> dict:
        return {"entity": self.entity, "arm": self.arm_, "frames": self.frames_,
                "n_states": int(self.n_states_), "bic": {str(k): v for k, v in
                                                         self.bic_.items()},
                "loglik": self.loglik_, "mps": self.mps_}
