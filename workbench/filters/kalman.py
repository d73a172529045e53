"""The exact reference filter: one run, one step at a time, method.md §6 line by line.

:class:`AdaptiveKalmanFilter` is the plain-numpy, unbatched twin of the engine
:func:`~workbench.filters.kalman.run_filters`: the same filter (KF, strong tracking, Sage–Husa,
ASTKF as :class:`~workbench.filters.kalman.FilterSettings`), written for reading, in the style
of filterpy (``predict(u)`` then ``update(y)``; attributes ``x, P, Q, R, K, y, S``). The batched
engine is proven equal to it step by step in ``tests/test_filter_reference.py``.

Paper equations are numbered here by their order of display in the paper, a count that
matches the paper's own citation of the SVD as Eq. (4) (its citation of the filter recursion
as Eqs. (8)-(9) matches no count): the prior x^-_k = A x^_{k-1} + B u_{k-1} is Eq. (18),
P^-_k = A P A^T + Q Eq. (19), the gain Eq. (20), the posterior Eq. (21), its covariance
Eq. (22) (used here in Joseph form) and the Sage–Husa Q update Eq. (23). Steps 1-9 are those
of method.md §6.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import ConfigError
from workbench.filters.settings import PRESETS, FilterSettings

#: tr M_k at or below this counts as zero: lambda_k = 1 (method.md §6 step 4)
TR_M_ZERO = 1e-300


def floor_eigenvalues(m: np.ndarray, eps: float) -> tuple[np.ndarray, bool]:
    """Symmetrise M and raise its eigenvalues below eps tr(M)/n to that floor.

    Parameters
    ----------
    m : numpy.ndarray
        (n, n) matrix (a Q or R estimate).
    eps : float
        Relative floor (``FilterSettings.eps``).

    Returns
    -------
    (numpy.ndarray, bool)
        The projected matrix and whether it was changed (the ``psd_q`` / ``psd_r`` counters).

    Notes
    -----
    The safeguard of method.md §6: M = (M + M^T)/2; if its smallest eigenvalue is not above
    the floor f = eps tr(M)/n (at least eps 1e-12, for a trace <= 0), M = V max(L, f) V^T.
    A matrix whose eigenvalues all exceed the floor is returned symmetrised and otherwise
    untouched.
    """
    m = 0.5 * (m + m.T)
    floor = max(eps * np.trace(m) / m.shape[0], eps * 1e-12)
    lam, vec = np.linalg.eigh(m)
    if lam.min() > floor:
        return m, False
    return (vec * np.maximum(lam, floor)) @ vec.T, True


class AdaptiveKalmanFilter:
    """KF / STF / Sage–Husa / ASTKF for one run (method.md §6; paper 2.3).

    Parameters
    ----------
    A : numpy.ndarray
        (n, n) state transition matrix.
    B : numpy.ndarray
        (n, m) input matrix.
    H : numpy.ndarray
        (q, n) observation matrix.
    settings : FilterSettings
        Which parts run (``PRESETS["kf"]``, ``["stf"]``, ``["sage_husa"]``, ``["astkf"]`` or any
        other combination of switches).
    x0 : numpy.ndarray, optional
        (n,) posterior x^_0 before the first prediction. Default 0. method.md's x^_0 = y_0 is
        ``np.linalg.pinv(H) @ y[0]``.
    P0 : numpy.ndarray, optional
        (n, n) its covariance. Default I (method.md's P_0 = R_0 holds on measured states only
        and needs the sensor map; ``workbench.estimate`` passes R_0 there and 1 elsewhere).
    Q0 : numpy.ndarray, optional
        (n, n) process noise covariance Q_0. Default 0.01 I, a placeholder of the scale of the
        tests: method.md's Q_0 is the covariance of the identification residuals, which only
        the caller has.
    R0 : numpy.ndarray, optional
        (q, q) measurement noise covariance R_0. Default 0.2 I (method.md: the known sensor
        noise in scaled units).

    Attributes
    ----------
    x, P : numpy.ndarray
        Posterior x^_k and its covariance P_k (after :meth:`update`).
    x_prior, P_prior : numpy.ndarray
        Prior x^-_k and its covariance. After :meth:`predict`, ``P_prior`` is A P A^T + Q
        (lambda = 1); :meth:`update` replaces it by lambda_k A P A^T + Q_{k-1}.
    Q, R : numpy.ndarray
        Noise covariances in force (Q_k, R_k after the update).
    K, y, S : numpy.ndarray
        Gain, innovation gamma_k and its covariance, on the observed rows ``obs``.
    obs : numpy.ndarray
        (q,) bool, rows observed at the last update.
    lam : float
        Fading factor lambda_k (1 when fading is off).
    nis : float
        Normalised innovation squared gamma^T S^-1 gamma.
    V : numpy.ndarray
        (q, q) V_k of the fading factor (only its observed diagonal block is updated).
    k : int
        Updates done.
    counters : dict of int
        Safeguard counts: ``psd_q``, ``psd_r`` (projections), ``lambda_capped``.
    theta, score : numpy.ndarray
        The adaptive filter's (log s_q, log s_r) and the last step's score dl_k/dtheta
        (``noise_scales``; :mod:`workbench.filters.scales`).

    Notes
    -----
    One step k is ``predict(u_{k-1})`` then ``update(y_k)``. The fading factor lambda_k needs
    the innovation gamma_k, which uses only the lambda-free prior mean, so :meth:`predict`
    forms x^-_k and A P_{k-1} A^T and :meth:`update` completes P^-_k = lambda_k A P A^T + Q_{k-1}
    once gamma_k is known (method.md §6 steps 2-5). Missing components (NaN in ``y``) drop out:
    the update, V, N and M use the observed rows only; the prediction goes on.

    Examples
    --------
    >>> import numpy as np
    >>> f = AdaptiveKalmanFilter(0.9 * np.eye(2), np.zeros((2, 1)), np.eye(2))
    >>> f.predict(np.zeros(1))
    >>> f.update(np.array([1.0, np.nan]))
    >>> f.obs.tolist()
    [True, False]
    """

    def __init__(
        self,
        A: np.ndarray,
        B: np.ndarray,
        H: np.ndarray,
        settings: FilterSettings = PRESETS["astkf"],
        *,
        x0: np.ndarray | None = None,
        P0: np.ndarray | None = None,
        Q0: np.ndarray | None = None,
        R0: np.ndarray | None = None,
    ) -> None:
        self.settings = settings
        self._T: np.ndarray | None = None
        self.D: np.ndarray | None = None
        self.set_model(A, B, H)
        q, n = self.H.shape
        self.x = np.zeros(n) if x0 is None else np.array(x0, float)
        self.P = np.eye(n) if P0 is None else np.array(P0, float)
        self.Q = 0.01 * np.eye(n) if Q0 is None else np.array(Q0, float)
        self.R = 0.2 * np.eye(q) if R0 is None else np.array(R0, float)
        for name, mat, shape in (
            ("x0", self.x, (n,)),
            ("P0", self.P, (n, n)),
            ("Q0", self.Q, (n, n)),
            ("R0", self.R, (q, q)),
        ):
            if mat.shape != shape:
                raise ConfigError(f"{name} has shape {mat.shape}; expected {shape}.")
        self._I = np.eye(n)
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()
        self.APA = self.P.copy()
        self.V = np.zeros((q, q))
        self.obs = np.ones(q, bool)
        self.K, self.y, self.S = np.zeros((n, q)), np.zeros(q), np.eye(q)
        self.lam, self.nis, self.k = 1.0, np.nan, 0
        self.counters = {"psd_q": 0, "psd_r": 0, "lambda_capped": 0}
        # the adaptive filter: Q = s_q Q_b, R = s_r R_0, theta = (log s_q, log s_r), and the
        # sensitivities of x and P to theta (workbench.filters.scales)
        self.Qb, self.R0 = self.Q.copy(), self.R.copy()
        self.theta, self.info = np.zeros(2), np.zeros((2, 2))
        self.dx, self.dP = np.zeros((2, n)), np.zeros((2, n, n))
        self.score = np.zeros(2)

    def set_model(
        self,
        A: np.ndarray,
        B: np.ndarray,
        H: np.ndarray | None = None,
        T: np.ndarray | None = None,
        D: np.ndarray | None = None,
    ) -> None:
        """Put a model in force from the next prediction on.

        Parameters
        ----------
        A, B : numpy.ndarray
            (n, n) and (n, m) model that forms the next prior.
        H : numpy.ndarray, optional
            (q, n) new observation matrix (reduced coordinates: H U^_k); default: unchanged.
        T : numpy.ndarray, optional
            (n, n) basis change (reduced coordinates: T_k = U^_k^T U^_(k-1)), applied before
            the next prior: x <- T x, P <- T P T^T, Q <- T Q T^T (method.md §4).
        D : numpy.ndarray, optional
            (q, m) direct input term of the measurement, y_k = H x_k + D u_k + v_k (a physics
            model driven by input forces); default: none.
        """
        self.D = None if D is None else np.array(D, float)
        self.A, self.B = np.array(A, float), np.array(B, float)
        if H is not None:
            self.H = np.array(H, float)
        if T is not None:
            self._T = np.array(T, float)
        n = self.A.shape[0]
        if self.A.shape != (n, n) or self.B.shape[0] != n or self.H.shape[1] != n:
            raise ConfigError(
                f"A {self.A.shape}, B {self.B.shape} and H {self.H.shape} do not fit: "
                "expected (n, n), (n, m) and (q, n)."
            )

    def predict(self, u: np.ndarray | None = None) -> None:
        """Step 1: prior mean x^-_k = A x^_{k-1} + B u_{k-1} (paper Eq. (18)) and A P A^T.

        Parameters
        ----------
        u : numpy.ndarray, optional
            (m,) input u_{k-1}; None for no input.
        """
        if self._T is not None:  # basis change before the prior
            T, self._T = self._T, None
            self.x, self.P, self.Q = T @ self.x, T @ self.P @ T.T, T @ self.Q @ T.T
            self.Qb = T @ self.Qb @ T.T
            self.dx, self.dP = self.dx @ T.T, T @ self.dP @ T.T
        self.x_prior = self.A @ self.x if u is None else self.A @ self.x + self.B @ u
        self.APA = self.A @ self.P @ self.A.T  # lambda_k scales it in update()
        self.P_prior = self.APA + self.Q  # Eq. (19); lambda_k = 1 until update()

    def update(self, y: np.ndarray, u: np.ndarray | None = None) -> None:
        """Steps 2-9: innovation, fading factor, P^-_k, Sage–Husa R, gain, posterior, Q.

        Parameters
        ----------
        y : numpy.ndarray
            (q,) measurement y_k; NaN where a component is missing.
        u : numpy.ndarray, optional
            (m,) input u_k of the direct term D u_k (models with ``D`` only).
        """
        s = self.settings
        y = np.asarray(y, float)
        if self.D is not None:  # y_k - D u_k: the part the state explains
            if u is None:
                raise ConfigError("a model with a direct input term D needs u_k in update().")
            y = y - self.D @ np.asarray(u, float)
        obs = np.isfinite(y)
        every = bool(obs.all())
        H = self.H if every else self.H[obs]
        # 2 innovation gamma_k = y_k - H x^-_k (observed rows)
        gamma = (y if every else y[obs]) - H @ self.x_prior
        # 3-4 fading factor (R_{k-1}, Q_{k-1}); 5 P^-_k = lambda_k A P_{k-1} A^T + Q_{k-1}
        lam = self._fading_factor(gamma, H, obs) if s.fading else 1.0
        P_prior = lam * self.APA + self.Q
        P_prior = 0.5 * (P_prior + P_prior.T)
        w = self._weight()
        # 6 optional Sage–Husa R_k = (1 - a) R_{k-1} + a (g g^T - H P^-_k H^T)
        if s.adapt_r and not s.psd_estimators:
            self._update_r(w, np.outer(gamma, gamma) - H @ P_prior @ H.T, obs)
        R = self.R if every else self.R[np.ix_(obs, obs)]  # R_k, or R_{k-1} before 6'
        # 7 gain K_k = P^- H^T S^-1, S = H P^- H^T + R (Eq. (20)): one solve S X = [H P^-, g]
        HP = H @ P_prior
        S = HP @ H.T + R
        X = np.linalg.solve(S, np.column_stack((HP, gamma)))
        K = X[:, :-1].T  # S and P^- are symmetric: (S^-1 H P^-)^T = P^- H^T S^-1
        # 8 posterior (Eq. (21)) and its covariance in Joseph form (Eq. (22))
        Kg = K @ gamma
        x = self.x_prior + Kg
        I_KH = self._I - K @ H
        P = I_KH @ P_prior @ I_KH.T + K @ R @ K.T
        P = 0.5 * (P + P.T)
        # 6' PSD-by-construction R (Akhlaghi et al. 2017) from the post-fit residual
        if s.adapt_r and s.psd_estimators:
            e = (y if every else y[obs]) - H @ x
            self._update_r(w, np.outer(e, e) + H @ P @ H.T, obs)
        # 9 Sage–Husa Q_k (Eq. (23))
        if s.adapt_q:
            self._update_q(w, np.outer(Kg, Kg), P, P_prior)
        # the adaptive filter's noise scales (Q_k, R_k for the next step)
        if s.noise_scales:
            self._update_scales(gamma, H, K, S, R, P_prior)
        self.nis = float(gamma @ X[:, -1]) if gamma.size else np.nan  # g^T S^-1 g
        self.x, self.P, self.P_prior = x, P, P_prior
        self.K, self.y, self.S, self.obs, self.lam = K, gamma, S, obs, lam
        self.k += 1

    def _fading_factor(self, gamma: np.ndarray, H: np.ndarray, obs: np.ndarray) -> float:
        """Steps 3-4: V_k, N_k, M_k and lambda_k over the observed rows."""
        s = self.settings
        o = np.ix_(obs, obs)
        gg = np.outer(gamma, gamma)
        # 3 V_1 = g g^T; V_k = (rho V_{k-1} + g g^T)/(1 + rho)
        self.V[o] = gg if self.k == 0 else (s.rho * self.V[o] + gg) / (1.0 + s.rho)
        # 4 N_k = V_k - beta R_{k-1} - H Q_{k-1} H^T; M_k = H A P_{k-1} A^T H^T
        N = self.V[o] - s.beta * self.R[o] - H @ self.Q @ H.T
        M = H @ self.APA @ H.T
        tr_m = np.trace(M)
        lam = np.trace(N) / tr_m if tr_m > TR_M_ZERO else 1.0
        lam = min(max(lam, 1.0), s.lambda_max)
        self.counters["lambda_capped"] += int(lam >= s.lambda_max)
        return float(lam)

    def _weight(self) -> float:
        """Sage–Husa weight: alpha, or d_k = (1 - b)/(1 - b^(k+1)), b = 1 - alpha, k from 1."""
        s = self.settings
        if s.weight == "constant":
            return s.alpha
        b, k = 1.0 - s.alpha, self.k + 1  # k: this update's number, the first is 1
        return (1.0 - b) / (1.0 - b ** (k + 1))

    def _update_r(self, w: float, R_hat: np.ndarray, obs: np.ndarray) -> None:
        """R_k = (1 - w) R_{k-1} + w R^ on the observed block, then the eigenvalue floor."""
        o = np.ix_(obs, obs)
        R = self.R.copy()
        R[o] = (1.0 - w) * self.R[o] + w * R_hat
        self.R, changed = floor_eigenvalues(R, self.settings.eps)
        self.counters["psd_r"] += int(changed)

    def _update_q(self, w: float, KggK: np.ndarray, P: np.ndarray, P_prior: np.ndarray) -> None:
        """Step 9: Q_k = (1 - w) Q_{k-1} + w Q^, then the eigenvalue floor.

        Q^ = K g g^T K^T + P_k - A P_{k-1} A^T (``paper``, Eq. (23)); ``consistent`` uses
        P^-_k - Q_{k-1} for A P A^T; with ``psd_estimators`` Q^ = K g g^T K^T (Mohamed &
        Schwarz 1999).
        """
        s = self.settings
        if s.psd_estimators:
            Q_hat = KggK
        elif s.q_form == "paper":
            Q_hat = KggK + P - self.APA
        else:
            Q_hat = KggK + P - (P_prior - self.Q)
        self.Q, changed = floor_eigenvalues((1.0 - w) * self.Q + w * Q_hat, s.eps)
        self.counters["psd_q"] += int(changed)

    def _update_scales(self, g, H, K, S, R, P_prior) -> None:
        """Recursive ML of s_q and s_r: sensitivities, score, information, one scoring step.

        See :mod:`workbench.filters.scales` for the equations; H, S, R and g are on the
        observed rows.
        """
        s, n = self.settings, self.x.shape[0]
        Si = np.linalg.inv(S)
        dxp = self.dx @ self.A.T  # dx^-_i = A dx_i
        dpp = self.A @ self.dP @ self.A.T
        dpp[0] += self.Q  # dQ/dlog s_q = Q
        dS = H @ dpp @ H.T
        dS[1] += R  # dR/dlog s_r = R
        dg = -dxp @ H.T
        dK = (dpp @ H.T - K @ dS) @ Si
        Sig = Si @ g
        score = np.array(
            [-0.5 * np.trace(Si @ dS[i]) + 0.5 * Sig @ dS[i] @ Sig - Sig @ dg[i] for i in (0, 1)]
        )
        F = np.array(
            [
                [0.5 * np.trace(Si @ dS[i] @ Si @ dS[j]) + dg[i] @ Si @ dg[j] for j in (0, 1)]
                for i in (0, 1)
            ]
        )
        self.score = score.copy()  # dl_k/dtheta of this step (before the prior)
        prec = s.scale_alpha / s.scale_prior**2  # the prior on theta, spread over the memory
        score -= prec * self.theta
        F += prec * np.eye(2)
        if not s.scale_r:  # s_r stays 1
            score[1], F[0, 1], F[1, 0], F[1, 1] = 0.0, 0.0, 0.0, 1.0
        for i in (0, 1):  # posterior sensitivities
            self.dx[i] = dxp[i] + dK[i] @ g + K @ dg[i]
            dp = (np.eye(n) - K @ H) @ dpp[i] - dK[i] @ H @ P_prior
            self.dP[i] = 0.5 * (dp + dp.T)
        a = s.scale_alpha
        self.info = F.copy() if self.k == 0 else self.info + a * (F - self.info)
        ridge = 1e-6 * max(np.trace(self.info), 1e-300)
        self.theta = self.theta + a * np.linalg.solve(self.info + ridge * np.eye(2), score)
        self.theta = np.clip(self.theta, np.log(s.scale_min), np.log(s.scale_max))
        if not s.scale_r:
            self.theta[1] = 0.0
        self.Q = np.exp(self.theta[0]) * self.Qb
        self.R = np.exp(self.theta[1]) * self.R0
