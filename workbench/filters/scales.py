"""Recursive maximum likelihood of two noise scales: the ``adaptive`` filter's noise estimate.

The plain KF's noise covariances are Q_0 (the identification residuals) and R_0 (the known
sensor noise). The ``adaptive`` preset keeps their shapes and estimates two scales,
Q_k = s_q Q_0 and R_k = s_r R_0, θ = (log s_q, log s_r), by maximising the innovation
likelihood recursively (a recursive prediction-error method, Ljung & Söderström 1983, with
Fisher scoring; the KF sensitivity equations as in Gupta & Mehra 1974):

    l_k(θ) = -1/2 (log det S_k + g_k^T S_k^-1 g_k),

    ∂l_k/∂θ_i = -1/2 tr(S^-1 ∂S_i) + 1/2 (S^-1 g)^T ∂S_i (S^-1 g) - (S^-1 g)^T ∂g_i,
    F_k,ij = 1/2 tr(S^-1 ∂S_i S^-1 ∂S_j) + ∂g_i^T S^-1 ∂g_j (expected information),

    F¯_k = F¯_{k-1} + a (F_k - F¯_{k-1}),  θ_k = θ_{k-1} + a F¯_k^-1 ∂l_k/∂θ,

clipped to [log scale_min, log scale_max]; a = ``scale_alpha`` (memory 1/a steps; default 400
steps = 10 s at 40 Hz). The sensitivities ∂x, ∂P of the filter to each θ_i are carried with the
filter (for one step, with F¯_0 = F_1 at the first update):

    ∂P^-_i = A ∂P_i A^T + [i = q] Q,     ∂S_i = H ∂P^-_i H^T + [i = r] R,
    ∂x^-_i = A ∂x_i,  ∂g_i = -H ∂x^-_i,  ∂K_i = (∂P^-_i H^T - K ∂S_i) S^-1,
    ∂x_i = ∂x^-_i + ∂K_i g + K ∂g_i,     ∂P_i = (I - K H) ∂P^-_i - ∂K_i H P^-.

Why the likelihood and not covariance matching (Mehra 1970; a two-scale least-squares fit of
E[g g^T] = H A P A^T H^T + s_q H Q_0 H^T + s_r R_0 was tried first): at 40 Hz the one-step Q is
small beside H A P A^T H^T + R, so the lag-0 moment determines s_q poorly (on a synthetic
oscillator with a 200 s memory its estimate of a true s_q = 1 ranged 0.57–1.37 over four
seeds); the information about Q is in the innovations' correlation over the filter's time
scale, which the ∂g terms carry. The estimates are positive by construction (no eigenvalue
floor; the paper's Sage–Husa Q update fires its floor 379–2781 times per OpenFAST sample).
"""

from __future__ import annotations

import numpy as np

#: ridge added to the 2 x 2 information (relative to its trace): a direction the data do not
#: inform (e.g. s_q and s_r from one scalar channel at lag 0) is not moved
RIDGE = 1e-6


def scoring_step(
    theta: np.ndarray,
    info: np.ndarray,
    score: np.ndarray,
    fisher: np.ndarray,
    alpha: np.ndarray,
    first: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """One step of recursive Fisher scoring.

    Parameters
    ----------
    theta : numpy.ndarray
        (B, 2) log scales before the step.
    info : numpy.ndarray
        (B, 2, 2) averaged information F¯_{k-1}.
    score, fisher : numpy.ndarray
        (B, 2) score ∂l_k/∂θ and (B, 2, 2) information F_k of this step.
    alpha : numpy.ndarray
        (B,) step weight a.
    first : bool
        First update: F¯ = F_k.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Unclipped θ_k and F¯_k.
    """
    a = alpha[:, None, None]
    info = fisher.copy() if first else info + a * (fisher - info)
    tr = np.einsum("bii->b", info)
    reg = info + (RIDGE * np.maximum(tr, 1e-300))[:, None, None] * np.eye(2)
    step = np.linalg.solve(reg, score[:, :, None])[..., 0]
    return theta + alpha[:, None] * step, info
