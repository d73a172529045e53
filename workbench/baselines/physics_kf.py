"""The steady-state Kalman filter of the physics baseline on one record's linear model.

:class:`PhysicsKalman` appends the output-bias random walks to the linearisation, forms Q and
R in scaled outputs, solves the Riccati equation and runs the filter
(:mod:`workbench.filters.steady`); :mod:`workbench.baselines.physics` builds one per run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from workbench.data.schema import STATES
from workbench.filters.steady import run_steady_state, steady_state_gain

if TYPE_CHECKING:
    from workbench.baselines.physics_settings import PhysicsSettings


class PhysicsKalman:
    """The steady-state KF of one run: the model with output-bias random walks, Q, R, gain.

    Scaled outputs y_s = (y - mean) / scale: C_s = C / scale, R = diag((sigma_v / scale)^2),
    Q = B diag((u sigma_w)^2 + q_extra) B^T + 1e-12 I; the biases are random walks of step
    ``bias_std`` on the measured outputs (unmeasured ones would be unobservable).

    Parameters
    ----------
    lm : LinearModel
        The closed-loop linearisation (with the sample's drag).
    mask : numpy.ndarray
        (16,) bool, the measured states.
    noise : numpy.ndarray
        (q,) sensor noise std of the measured states, physical units.
    scale : numpy.ndarray
        (16,) output scale.
    settings : PhysicsSettings
        ``input_uncertainty``, ``bias_std`` and ``riccati``.
    extra_var : numpy.ndarray
        (14,) white-noise variance added to each input's process noise.
    """

    def __init__(self, lm, mask, noise, scale, settings: PhysicsSettings, extra_var) -> None:
        self.lm, self.mask, self.scale, self.settings = lm, mask, scale, settings
        self.extra_var = extra_var
        self.c_all = lm.C / scale[:, None]
        self.d_all = lm.D / scale[:, None]
        self.off_all = np.zeros(len(STATES))
        self.r = np.diag((noise / scale[mask]) ** 2)

    def _model(self, q: np.ndarray) -> tuple:
        """(A, B, C, C_all, Q) with the bias states appended (when ``bias_std`` > 0)."""
        lm, mask = self.lm, self.mask
        a_m, b_m, c, c_all = lm.A, lm.B, self.c_all[mask], self.c_all
        if self.settings.bias_std > 0:  # biases absorb slow offsets of linearisation and record
            nb, na = int(mask.sum()), lm.A.shape[0]
            a_m = np.block([[lm.A, np.zeros((na, nb))], [np.zeros((nb, na)), np.eye(nb)]])
            b_m = np.vstack([lm.B, np.zeros((nb, lm.B.shape[1]))])
            c = np.hstack([c, np.eye(nb)])
            c_all = np.hstack([c_all, np.eye(len(STATES))[:, mask]])
            bias_q = self.settings.bias_std**2 * np.eye(nb)
            q = np.block([[q, np.zeros((na, nb))], [np.zeros((nb, na)), bias_q]])
        return a_m, b_m, c, c_all, q

    def design(self, meas, w, y_eq, mean, steps) -> dict:
        """The model with biases, Q, R and the scaled measurement deviations of one run.

        Parameters
        ----------
        meas : numpy.ndarray
            (T, 16) measurements, physical units.
        w : numpy.ndarray
            (T, 14) exogenous inputs.
        y_eq : numpy.ndarray
            (T, 16) equilibrium outputs, physical units.
        mean : numpy.ndarray
            (16,) scaler mean.
        steps : tuple of int
            (kstart, k0, k1): filter start, segment start, end.

        Returns
        -------
        dict
            ``A``, ``B``, ``C`` (measured rows), ``C_all``, ``D`` (measured rows), ``D_all``,
            ``Q``, ``R`` and ``y`` (T, q) scaled deviations from the equilibrium.
        """
        lm, mask, std = self.lm, self.mask, self.scale
        kstart, k0, _ = steps
        wstd = w[kstart:k0].std(axis=0)
        q = lm.B @ np.diag((self.settings.input_uncertainty * wstd) ** 2 + self.extra_var) @ lm.B.T
        q += 1e-12 * np.eye(lm.order)
        a_m, b_m, c, c_all, q = self._model(q)
        y = ((meas - mean) / std)[:, mask] - ((y_eq - mean) / std)[:, mask]
        return {
            "A": a_m,
            "B": b_m,
            "C": c,
            "C_all": c_all,
            "D": self.d_all[mask],
            "D_all": self.d_all,
            "Q": q,
            "R": self.r,
            "y": y,
        }

    def filter(
        self,
        meas: np.ndarray,
        w: np.ndarray,
        y_eq: np.ndarray,
        mean: np.ndarray,
        steps: tuple[int, int, int],
    ) -> np.ndarray:
        """(T, 16) scaled estimates (NaN outside the filtered steps).

        Parameters
        ----------
        meas, w, y_eq, mean, steps
            As :meth:`design`.

        Returns
        -------
        numpy.ndarray
            (T, 16) estimates, scaled by the caller's mean and this run's scale.
        """
        kstart, _, k1 = steps
        m = self.design(meas, w, y_eq, mean, steps)
        gain = steady_state_gain(m["A"], m["C"], m["Q"], m["R"], method=self.settings.riccati)
        outputs = (m["C_all"], m["D_all"], self.off_all)
        offset = self.off_all[self.mask]
        est = run_steady_state(
            m["A"], m["B"], m["C"], m["D"], offset, gain, m["y"], w, kstart, k1, outputs=outputs
        )
        est += (y_eq - mean) / self.scale
        return est
