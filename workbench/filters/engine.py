"""The batched filter engine: KF, strong tracking, Sage–Husa and ASTKF as settings of one code.

The fast path. :class:`FilterBank` holds B independent runs (e.g. 32 samples x 4 filter
variants) and advances them in lockstep: each :meth:`FilterBank.step` is a handful of stacked
numpy operations on (B, n, n) arrays, so the per-run cost falls with the batch size
(``benchmarks/bench_filter.py``). It computes exactly what the single-run reference
:class:`~workbench.filters.kalman.AdaptiveKalmanFilter` computes, step for step (tests).

Standard KF (method.md §6): x^- = A x^ + B u; P^- = A P A^T + Q;
K = P^- H^T (H P^- H^T + R)^-1 (a linear solve, never an inverse); x^ = x^- + K (y - H x^-);
P = (I - K H) P^- (I - K H)^T + K R K^T (Joseph form). Missing measurements (NaN components)
drop out of the update exactly: their rows of H are zeroed and their rows/columns of R replaced
by the identity, which gives the same gain and covariance as the update on the observed rows
alone, and they are skipped in V, N, M of the fading factor.

ASTKF step order (method.md §6, indices as written there): 1 prior; 2 innovation; 3 V_k;
4 N_k, M_k, lambda_k; 5 P^-_k = lambda_k A P A^T + Q_{k-1}; 6 optional Sage–Husa R; 7 gain;
8 posterior and Joseph P_k; 9 Sage–Husa Q_k = (1 - a) Q_{k-1} + a (K g g^T K^T + P_k - A P A^T)
("paper" form; "consistent" replaces A P A^T by P^-_k - Q_{k-1}). Safeguards (always on,
counted): symmetrisation; eigenvalue floor after every Q/R update (fed back); lambda capped.

:func:`run_filters` drives a bank over whole records with models from a
:class:`~workbench.models.source.ModelSource` and refresh decisions from a
:class:`~workbench.models.source.RefreshPolicy`, and keeps what is asked for
(:mod:`workbench.filters.recorder`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dposv

from workbench.errors import ConfigError
from workbench.filters.astkf import fading_factor, project_psd, sage_husa_weight
from workbench.filters.recorder import FilterResult, Recorder, nees
from workbench.filters.scales import scoring_step
from workbench.filters.settings import FilterSettings
from workbench.models.source import ModelSource, ModelStep, RefreshPolicy

__all__ = ["FilterBank", "FilterResult", "StepOutput", "nees", "run_filters"]


@dataclass
class StepOutput:
    """What one :meth:`FilterBank.step` produced besides the new posterior (``bank.x``).

    Attributes
    ----------
    x_prior : numpy.ndarray
        (B, n) priors x^-_k.
    P_prior : numpy.ndarray
        (B, n, n) prior covariances P^-_k (lambda-scaled).
    A_eff : numpy.ndarray
        (B, n, n) transition from the previous posterior's coordinates (A T with a basis change).
    h : numpy.ndarray
        (B, q, n) or (q, n) observation matrix used (H_k).
    lam, nis : numpy.ndarray
        (B,) fading factor and normalised innovation squared g^T S^-1 g.
    n_obs : numpy.ndarray
        (B,) observed rows.
    """

    x_prior: np.ndarray
    P_prior: np.ndarray
    A_eff: np.ndarray
    h: np.ndarray
    lam: np.ndarray
    nis: np.ndarray
    n_obs: np.ndarray


class FilterBank:
    """B filter runs advanced in lockstep (the batched fast path).

    Parameters
    ----------
    settings : list of FilterSettings
        One per run.
    h : numpy.ndarray
        (q, n) observation matrix (steps may override it with ``ModelStep.H``).
    x0, p0, q0, r0 : numpy.ndarray
        (B, n), (B, n, n), (B, n, n), (B, q, q): the posterior before the first step, its
        covariance, the process and measurement noise covariances.

    Attributes
    ----------
    x, P, Q, R : numpy.ndarray
        Current posterior, its covariance, and the current Q and R (Sage–Husa adapts them).
    counters : dict of numpy.ndarray
        Safeguard counts per run: ``psd_q``, ``psd_r`` (eigenvalue floors), ``lambda_capped``.
    """

    def __init__(self, settings, h, x0, p0, q0, r0) -> None:
        self.x = np.array(x0, float)
        bsz, n = self.x.shape
        h = np.asarray(h, float)
        if h.ndim != 2 or h.shape[1] != n:
            raise ConfigError(f"h has shape {h.shape}; expected (q, {n}) for {n} states.")
        if len(settings) != bsz:
            raise ConfigError(f"{len(settings)} filter settings for {bsz} runs.")
        self.h, self.n, self.q = h, n, h.shape[0]
        self._eye_n, self._eye_q = np.eye(n), np.eye(self.q)
        self._h_eye = _is_eye(h)
        self.P = np.array(p0, float)
        self.Q = np.array(q0, float)
        self.R = np.array(r0, float)
        self._params(settings)
        self.v = np.zeros((bsz, self.q))  # diagonal of V_k (only its traces enter lambda)
        self.first = True
        self.k_upd = np.zeros(bsz)
        self.counters = {k: np.zeros(bsz, int) for k in ("psd_q", "psd_r", "lambda_capped")}
        # the adaptive filter's noise scales: Q = s_q Q_b, R = s_r R_0 (workbench.filters.scales)
        self.q_scale, self.r_scale = np.ones(bsz), np.ones(bsz)
        self.Qb, self.R0 = self.Q.copy(), self.R.copy()
        self.theta, self.info = np.zeros((bsz, 2)), np.zeros((bsz, 2, 2))
        self.dx, self.dP = np.zeros((bsz, 2, n)), np.zeros((bsz, 2, n, n))

    def _params(self, settings) -> None:
        """Per-run switches and constants as arrays."""
        col = lambda f: np.array([getattr(s, f) for s in settings])  # noqa: E731
        self.fade, self.aq, self.ar = col("fading"), col("adapt_q"), col("adapt_r")
        self.rho, self.beta = col("rho").astype(float), col("beta").astype(float)
        self.lam_max, self.alpha = col("lambda_max").astype(float), col("alpha").astype(float)
        self.classical = np.array([s.weight == "classical" for s in settings])
        self.consistent = np.array([s.q_form == "consistent" for s in settings])
        self.psd_est = col("psd_estimators").astype(bool)
        self.eps = col("eps").astype(float)  # per run: the floor of the PSD projection
        self.ns, self.ns_r = col("noise_scales").astype(bool), col("scale_r").astype(bool)
        self.ns_alpha = col("scale_alpha").astype(float)
        self.ns_lo, self.ns_hi = np.log(col("scale_min")), np.log(col("scale_max"))
        self.ns_idx = np.nonzero(self.ns)[0]
        self.ns_prec = 1.0 / col("scale_prior").astype(float) ** 2  # 0 for an infinite prior
        # which parts any run uses (plain bools: tested at every step)
        self.any = {
            k: bool(getattr(self, k).any())
            for k in ("fade", "aq", "ar", "classical", "consistent", "psd_est", "ns")
        }
        # the runs whose Q (R) is adapted: only their estimates are formed and projected
        self.aq_idx = _subset(self.aq)
        self.r_pre, self.r_post = self.ar & ~self.psd_est, self.ar & self.psd_est
        self.any_r_pre, self.any_r_post = bool(self.r_pre.any()), bool(self.r_post.any())
        self.r_pre_idx, self.r_post_idx = _subset(self.r_pre), _subset(self.r_post)

    def step(
        self, model: ModelStep, u_prev: np.ndarray, y: np.ndarray, u: np.ndarray | None = None
    ) -> StepOutput:
        """One prior and update of every run (method.md §6 steps 1–9).

        Parameters
        ----------
        model : ModelStep
            The model in force (A, B; H, T in reduced coordinates).
        u_prev : numpy.ndarray
            (B, m) inputs u_{k-1}.
        y : numpy.ndarray
            (B, q) measurements y_k (NaN where missing).
        u : numpy.ndarray, optional
            (B, m) inputs u_k, for a model with a direct input term ``D``.

        Returns
        -------
        StepOutput
            The new posterior is ``self.x`` / ``self.P``.
        """
        if model.D is not None:  # y_k - D u_k: the part the state explains
            if u is None:
                raise ConfigError("a model with a direct input term D needs u_k.")
            y = y - (model.D @ u[:, :, None])[..., 0]
        a, a_eff = model.A, model.A
        hb = self.h if model.H is None else model.H
        if model.T is not None:  # z <- T z, P <- T P T^T, Q <- T Q T^T (method.md §4)
            t_k = model.T
            self.x = (t_k @ self.x[:, :, None])[..., 0]
            self.P = t_k @ self.P @ t_k.transpose(0, 2, 1)
            self.Q = t_k @ self.Q @ t_k.transpose(0, 2, 1)
            if self.any["ns"]:  # the adaptive filter's base Q and sensitivities follow
                self.Qb = t_k @ self.Qb @ t_k.transpose(0, 2, 1)
                self.dx = (t_k[:, None] @ self.dx[..., None])[..., 0]
                self.dP = t_k[:, None] @ self.dP @ t_k.transpose(0, 2, 1)[:, None]
            a_eff = a @ t_k
        # 1 prior
        xp = (a @ self.x[:, :, None] + model.B @ u_prev[:, :, None])[..., 0]
        apa = a @ self.P @ a.transpose(0, 2, 1)
        # 2 innovation (observed rows only)
        inn = _Innovation(y, xp, hb, model.H is None and self._h_eye)
        # 3-5 fading factor and prior covariance
        fade = self.any["fade"]
        lam = self._fading(inn, apa) if fade else np.ones(xp.shape[0])
        pm = lam[:, None, None] * apa + self.Q if fade else apa + self.Q
        pm = 0.5 * (pm + pm.transpose(0, 2, 1))
        w = self._weight()
        hpm = pm if inn.plain else inn.hm @ pm
        # 6 optional Sage-Husa R (the PSD estimator form updates R after the posterior)
        if self.any_r_pre:
            self._adapt_r(inn, hpm, w)
        # 7-8 gain, posterior, Joseph covariance
        kg, nis = self._update(inn, xp, pm, hpm)
        if self.any_r_post:
            self._adapt_r_post(inn, w)
        # 9 Sage-Husa Q
        if self.any["aq"]:
            self._adapt_q(kg, pm, apa, w)
        # the adaptive filter's noise scales (Q_k, R_k for the next step)
        if self.any["ns"]:
            self._adapt_scales(inn, a, pm)
        self.first = False
        self.k_upd += 1
        return StepOutput(xp, pm, a_eff, hb, lam, nis, inn.n_obs)

    def _fading(self, inn: _Innovation, apa: np.ndarray) -> np.ndarray:
        """Steps 3–4: V_k, N_k, M_k and lambda_k (method.md §6; paper's eqs. of the STF)."""
        if inn.plain:
            hqh_d = np.diagonal(self.Q, axis1=1, axis2=2)
            hapah_d = np.diagonal(apa, axis1=1, axis2=2)
        else:
            hqh_d = np.einsum("kqn,kqn->kq", inn.hm @ self.Q, inn.hm)
            hapah_d = np.einsum("kqn,kqn->kq", inn.hm @ apa, inn.hm)
        self.v, lam = fading_factor(
            self.v,
            inn.gamma,
            inn.obs,
            self.first,
            self.rho,
            self.beta,
            self.lam_max,
            np.einsum("kii->ki", self.R),
            hqh_d,
            hapah_d,
        )
        lam = np.where(self.fade, lam, 1.0)
        self.counters["lambda_capped"] += (lam >= self.lam_max) & self.fade
        return lam

    def _weight(self) -> np.ndarray:
        """(B, 1, 1) Sage–Husa weight: constant alpha or the classical d_k."""
        w = self.alpha
        if self.any["classical"]:
            w = np.where(self.classical, sage_husa_weight(w, self.k_upd + 1, "classical"), w)
        return w[:, None, None]

    def _adapt_r(self, inn: _Innovation, hpm: np.ndarray, w: np.ndarray) -> None:
        """Step 6: R_k = (1 - a) R_{k-1} + a (g g^T - H P^- H^T), observed block only.

        Formed and projected for the runs that adapt R before the gain only.
        """
        i = self.r_pre_idx
        hph = _rows(hpm, i) if inn.plain else _rows(hpm, i) @ _rows(inn.hm, i).transpose(0, 2, 1)
        g, r, wi = _rows(inn.gamma, i), _rows(self.R, i), _rows(w, i)
        self._set_r((1.0 - wi) * r + wi * (g[:, :, None] * g[:, None, :] - hph), inn, i)

    def _adapt_r_post(self, inn: _Innovation, w: np.ndarray) -> None:
        """PSD estimator of R after the posterior: R^ = e e^T + H P H^T, e = y - H x^.

        (Akhlaghi et al. 2017); the gain of this step used R_{k-1}. Formed and projected for
        the runs that use it only.
        """
        i = self.r_post_idx
        x, p, y0 = _rows(self.x, i), _rows(self.P, i), _rows(inn.y0, i)
        hm = None if inn.plain else _rows(inn.hm, i)
        hx = x if inn.plain else (hm @ x[:, :, None])[..., 0]
        e = (y0 - hx) * (1.0 if inn.obs is None else _rows(inn.obs, i))
        hph = p if inn.plain else hm @ p @ hm.transpose(0, 2, 1)
        r, wi = _rows(self.R, i), _rows(w, i)
        self._set_r((1.0 - wi) * r + wi * (e[:, :, None] * e[:, None, :] + hph), inn, i)

    def _set_r(self, r_new: np.ndarray, inn: _Innovation, i: np.ndarray | None) -> None:
        """Observed block of the new R, projected (eigenvalue floor), on runs ``i`` (None: all)."""
        if inn.obs is not None:
            r_new = np.where(_rows(inn.both, i), r_new, _rows(self.R, i))
        r_new, bad = project_psd(r_new, _rows(self.eps, i))
        if i is None:
            self.counters["psd_r"] += bad
            self.R = r_new
        else:
            self.counters["psd_r"][i] += bad
            self.R = self.R.copy()
            self.R[i] = r_new

    def _update(self, inn: _Innovation, xp, pm, hpm) -> tuple[np.ndarray, np.ndarray]:
        """Steps 7–8: S = H P^- H^T + R, K = P^- H^T S^-1, posterior and Joseph P."""
        n = self.n
        if inn.obs is None:
            r_eff = self.R
            s_mat = (hpm if inn.plain else hpm @ inn.hm.transpose(0, 2, 1)) + self.R
        else:  # observed block of R, identity on missing rows
            r_eff = np.where(inn.both, self.R, 0.0) + (~inn.obs)[:, :, None] * self._eye_q
            s_mat = hpm @ inn.hm.transpose(0, 2, 1) + r_eff
        sol = _spd_solve(s_mat, np.concatenate([hpm, inn.gamma[:, :, None]], axis=2))
        kt = sol[:, :, :n]  # S^-1 H P^-
        gain = kt.transpose(0, 2, 1)
        kg = (gain @ inn.gamma[:, :, None])[..., 0]
        self.x = xp + kg
        ikh = self._eye_n - (gain if inn.plain else gain @ inn.hm)
        p = ikh @ pm @ ikh.transpose(0, 2, 1) + gain @ r_eff @ kt
        self.P = 0.5 * (p + p.transpose(0, 2, 1))
        nis = (inn.gamma * sol[:, :, n]).sum(axis=1)  # g^T S^-1 g over the observed rows
        if self.any["ns"]:
            self._upd = (s_mat, gain)
        return kg, np.where(inn.n_obs > 0, nis, np.nan)

    def _adapt_q(self, kg, pm, apa, w) -> None:
        """Step 9: Q_k = (1 - a) Q_{k-1} + a (K g g^T K^T + P_k - A P A^T) (paper form).

        Formed and projected for the runs that adapt Q only.
        """
        i = self.aq_idx
        kg, q, apa = _rows(kg, i), _rows(self.Q, i), _rows(apa, i)
        kggk = kg[:, :, None] * kg[:, None, :]
        base = apa
        if self.any["consistent"]:
            base = np.where(_rows(self.consistent, i)[:, None, None], _rows(pm, i) - q, apa)
        term = kggk + _rows(self.P, i) - base
        if self.any["psd_est"]:
            term = np.where(_rows(self.psd_est, i)[:, None, None], kggk, term)
        wi = _rows(w, i)
        q_new, bad = project_psd((1.0 - wi) * q + wi * term, _rows(self.eps, i))
        if i is None:
            self.counters["psd_q"] += bad
            self.Q = q_new
        else:
            self.counters["psd_q"][i] += bad
            self.Q = self.Q.copy()
            self.Q[i] = q_new

    def _adapt_scales(self, inn: _Innovation, a: np.ndarray, pm: np.ndarray) -> None:
        """Recursive ML of s_q, s_r (:mod:`workbench.filters.scales`) on the adaptive runs.

        Carries the sensitivities dx_i, dP_i of the filter to theta = (log s_q, log s_r)
        through this step, forms the score and information of l_k, takes one Fisher-scoring
        step and puts Q_k = s_q Q_b, R_k = s_r R_0 in force for the next step.
        """
        i = self.ns_idx
        s_mat, gain = self._upd
        b, n = i.size, self.n
        am = np.broadcast_to(a, (self.x.shape[0], n, n))[i][:, None]
        hm = np.broadcast_to(self._eye_n, (b, n, n)) if inn.plain else inn.hm[i]
        h2, h2t = hm[:, None], hm.transpose(0, 2, 1)[:, None]
        r_m = self.R[i] if inn.obs is None else np.where(inn.both[i], self.R[i], 0.0)
        si = np.linalg.inv(s_mat[i])
        k, g = gain[i], inn.gamma[i]
        # prior sensitivities: dP^-_q gains Q, dS_r gains R
        dxp = (am @ self.dx[i][..., None])[..., 0]
        dpp = am @ self.dP[i] @ am.transpose(0, 1, 3, 2)
        dpp[:, 0] += self.Q[i]
        ds = h2 @ dpp @ h2t
        ds[:, 1] += r_m
        dg = -(h2 @ dxp[..., None])[..., 0]
        dk = (dpp @ h2t - k[:, None] @ ds) @ si[:, None]
        # score and expected information of l_k
        sg = (si @ g[:, :, None])[..., 0]
        sids = si[:, None] @ ds
        score = -0.5 * np.einsum("bijj->bi", sids)
        score += 0.5 * np.einsum("bq,biqr,br->bi", sg, ds, sg) - np.einsum("bq,biq->bi", sg, dg)
        fisher = 0.5 * np.einsum("bijk,blkj->bil", sids, sids)
        fisher += np.einsum("biq,bqr,bjr->bij", dg, si, dg)
        prec = (self.ns_alpha * self.ns_prec)[i]  # the prior on theta, spread over the memory
        score -= prec[:, None] * self.theta[i]
        fisher += prec[:, None, None] * np.eye(2)
        fixed_r = ~self.ns_r[i]
        score[fixed_r, 1] = 0.0
        fisher[fixed_r, 0, 1] = fisher[fixed_r, 1, 0] = 0.0
        fisher[fixed_r, 1, 1] = 1.0
        # posterior sensitivities
        self.dx[i] = dxp + (dk @ g[:, None, :, None])[..., 0] + (k[:, None] @ dg[..., None])[..., 0]
        dpn = (self._eye_n - k @ hm)[:, None] @ dpp - dk @ h2 @ pm[i][:, None]
        self.dP[i] = 0.5 * (dpn + dpn.transpose(0, 1, 3, 2))
        theta, self.info[i] = scoring_step(
            self.theta[i], self.info[i], score, fisher, self.ns_alpha[i], self.first
        )
        self.theta[i] = np.clip(theta, self.ns_lo[i, None], self.ns_hi[i, None])
        self.theta[i[fixed_r], 1] = 0.0
        self.q_scale[i], self.r_scale[i] = np.exp(self.theta[i, 0]), np.exp(self.theta[i, 1])
        self.Q[i] = self.q_scale[i, None, None] * self.Qb[i]
        self.R[i] = self.r_scale[i, None, None] * self.R0[i]


class _Innovation:
    """Step 2: the innovation g = y - H x^- over the observed rows, and their masks."""

    __slots__ = ("both", "gamma", "hm", "n_obs", "obs", "plain", "y0")

    def __init__(self, y: np.ndarray, xp: np.ndarray, hb: np.ndarray, h_eye: bool) -> None:
        bsz, q = y.shape
        if np.isfinite(y.sum()):  # every row observed (the common case: no masks)
            self.obs = self.both = None
            self.plain, self.y0, self.n_obs = h_eye, y, np.full(bsz, q)
            if h_eye:
                self.hm, self.gamma = None, y - xp
            else:
                self.hm = np.broadcast_to(hb, (bsz,) + hb.shape[-2:])
                self.gamma = y - (self.hm @ xp[:, :, None])[..., 0]
            return
        ok = np.isfinite(y)
        self.obs, self.plain = ok, False
        self.hm = hb * ok[:, :, None]
        self.y0 = np.where(ok, y, 0.0)
        self.gamma = self.y0 - (self.hm @ xp[:, :, None])[..., 0]
        self.both = ok[:, :, None] & ok[:, None, :]
        self.n_obs = ok.sum(axis=1)


def _subset(runs: np.ndarray) -> np.ndarray | None:
    """Indices of the ``runs`` (bool mask) of a bank, or None when they are all of them."""
    return None if runs.all() else np.nonzero(runs)[0]


def _rows(a: np.ndarray, i: np.ndarray | None) -> np.ndarray:
    """The runs ``i`` of a per-run array (all of it for None)."""
    return a if i is None else a[i]


def _is_eye(h: np.ndarray) -> bool:
    return h.shape[0] == h.shape[1] and np.array_equal(h, np.eye(h.shape[0]))


def _spd_solve(s_mat: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve S X = RHS for a stack of symmetric positive definite S (LAPACK dposv per matrix).

    Falls back to a general LU solve for any matrix that is not numerically positive definite.
    """
    out = np.empty_like(rhs)
    for i in range(s_mat.shape[0]):
        _, xi, info = dposv(s_mat[i], rhs[i], lower=1)
        out[i] = xi if info == 0 else np.linalg.solve(s_mat[i], rhs[i])
    return out


def run_filters(
    y: np.ndarray,
    u: np.ndarray,
    h: np.ndarray,
    settings: list[FilterSettings],
    models: ModelSource,
    *,
    x0: np.ndarray,
    p0: np.ndarray,
    q0: np.ndarray,
    r0: np.ndarray,
    start: int,
    dt: float,
    refresh: RefreshPolicy | None = None,
    calibration_end: int | None = None,
    rows: np.ndarray | None = None,
    first: int | None = None,
    store_cov: np.ndarray | None = None,
    store_models: np.ndarray | None = None,
    model_steps: np.ndarray | None = None,
    truth: np.ndarray | None = None,
) -> FilterResult:
    """Run a batch of filters over records.

    Parameters
    ----------
    y : numpy.ndarray
        (S, T, q) measurements (NaN where missing), one record per run or shared (``rows``).
    u : numpy.ndarray
        (S, T, m) inputs.
    h : numpy.ndarray
        (q, n) observation matrix (shared; reduced-coordinate sources give H_k per step).
    settings : list of FilterSettings
        One per run.
    models : ModelSource
        The models in force (:mod:`workbench.models.source`).
    x0, p0, q0, r0 : numpy.ndarray
        (B, n), (B, n, n), (B, n, n), (B, q, q) initial posterior at ``start - 1``, its
        covariance, process and measurement noise covariances.
    start : int
        First step with a prior (the posterior at ``start - 1`` is ``x0``).
    dt : float
        Step, s (threshold-rule durations).
    refresh : RefreshPolicy, optional
        When runs take new models (default ``every``).
    calibration_end : int, optional
        Step at which the threshold rule's calibration ends (default start + calibration_s/dt).
    rows : numpy.ndarray of int, optional
        (B,) the record of ``y`` / ``u`` each run filters (default: run i filters record i).
    first : int, optional
        First step kept in the per-step outputs (default ``start - 1``); earlier steps are
        filtered but not stored (bounded memory on long records).
    store_cov : numpy.ndarray of bool, optional
        (B,) runs whose covariances and transitions are stored (RTS smoothing).
    store_models : numpy.ndarray of bool, optional
        (B,) runs whose full-state models are stored at ``model_steps``.
    model_steps : numpy.ndarray of int, optional
        Absolute steps at which ``store_models`` runs keep their model.
    truth : numpy.ndarray, optional
        (S, T, n_t) true values of the first n_t states, per record, for the NEES diagnostic
        only (never used by the filters).

    Returns
    -------
    FilterResult
    """
    y, u = np.asarray(y, float), np.asarray(u, float)
    rows = _run_rows(y, np.asarray(x0).shape[0], rows, start)
    bank = FilterBank(settings, h, x0, p0, q0, r0)
    tracker = (refresh or RefreshPolicy()).tracker(rows.size, bank.n, start, dt, calibration_end)
    first = start - 1 if first is None else int(first)
    keep = {"cov": store_cov, "models": store_models, "steps": model_steps, "truth": truth}
    rec = _filter_records(bank, tracker, models, y, u, rows, start, first, keep)
    return rec.result(bank, tracker)


def _run_rows(y: np.ndarray, bsz: int, rows: np.ndarray | None, start: int) -> np.ndarray:
    """The record each of ``bsz`` runs filters, checked together with ``start``."""
    rows = np.arange(bsz) if rows is None else np.asarray(rows, int)
    t_len = y.shape[1]
    if rows.shape != (bsz,) or y.shape[0] <= rows.max():
        raise ConfigError(f"rows must give one of the {y.shape[0]} records for each of {bsz} runs.")
    if not (1 <= start < t_len):
        raise ConfigError(f"start must be within 1..{t_len - 1}, got {start}.")
    return rows


def _filter_records(
    bank: FilterBank, tracker, models: ModelSource, y, u, rows, start: int, first: int, keep
) -> Recorder:
    """The loop of :func:`run_filters`: steps ``start`` .. T - 1 of every run, recorded."""
    t_len = y.shape[1]
    rec = None
    for k in range(start, t_len):
        step = models.model(k, tracker.wants(k), bank.x)
        if rec is None:
            rec = _recorder(bank, step, rows, t_len, start, first, keep)
        out = bank.step(step, u[rows, k - 1], y[rows, k], u[rows, k])
        rec.step(k, out, bank, step)
        if k + 1 < t_len:
            if step.D is not None and tracker.policy.kind == "threshold":
                raise ConfigError("the threshold refresh policy needs models without D.")
            tracker.observe(k, bank.x, step, out.h, u[rows, k], y[rows, k + 1])
            if k >= first:
                rec.ferr[:, k - first] = tracker.forecast_error
    return rec


def _recorder(
    bank: FilterBank, step: ModelStep, rows, t_len: int, start: int, first: int, keep: dict
) -> Recorder:
    """The recorder of a batch, sized by its first model, holding the posterior at start - 1."""
    bsz = rows.size
    mask = lambda m: np.zeros(bsz, bool) if m is None else np.asarray(m, bool)  # noqa: E731
    n_full = bank.n if step.U is None else step.U.shape[1]
    rec = Recorder(
        bsz,
        t_len,
        first,
        n_full,
        np.nonzero(mask(keep["cov"]))[0],
        np.nonzero(mask(keep["models"]))[0],
        np.zeros(0, int) if keep["steps"] is None else keep["steps"],
        None if keep["truth"] is None else np.asarray(keep["truth"], float),
        rows,
    )
    rec.posterior(start - 1, bank.x, bank.P, step.U if step.T is None else None)
    return rec
