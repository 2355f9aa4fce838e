"""Test B's low-frequency, human-like kinematic noise (Meli and Fiorini 2021, Section III-B).

The paper's power spectrum is S(f) = beta / f^lambda with lambda = 7.5, "so that frequencies above the
fundamental frequency 1.5 Hz of the human hand have power below 0.05 beta" (indeed S(1.5 Hz) = 0.048
beta). S diverges at f -> 0, so a finite noise needs a low-frequency end; the paper does not give
one. We use the smooth low-pass form

    S(f) = beta / (f_c^lambda + f^lambda),     f_c = 0.5 Hz,

which equals the paper's S(f) above the corner (within 0.4 % from 1.1 Hz on, always below it) and is
flat below it (slow, drifting deviations rather than a constant offset). Its variance is
beta * f_c^(1 - lambda) * (pi / lambda) / sin(pi / lambda), about 93 beta.

Units (the paper gives none): ``S`` is one-sided, in unit^2 / Hz with unit = 1 mm for positions,
1 degree for orientation (a rotation vector) and 1 degree for the jaw angle. So beta = 0.01 gives
deviations of about 1 mm / 1 degree (standard deviation), beta = 0.09 about 2.9 mm / 2.9 degrees.

Noise is drawn in the frequency domain (Gaussian Fourier coefficients of variance S(f) * fs * n / 2,
no DC term), seeded, independently per channel.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ringseg.errors import ParameterError

LAMBDA = 7.5
CORNER_HZ = 0.5
POSITION_UNIT_M = 1e-3
ANGLE_UNIT_RAD = float(np.deg2rad(1.0))


def spectrum(f: np.ndarray, beta: float, lam: float = LAMBDA, corner_hz: float = CORNER_HZ) -> np.ndarray:
    """One-sided power spectral density S(f) = beta / (f_c^lam + f^lam) (unit^2 / Hz)."""
    f = np.abs(np.asarray(f, dtype=float))
    return beta / (corner_hz ** lam + f ** lam)


def _check(beta: float, n: int, rate_hz: float) -> None:
    if not (np.isfinite(beta) and beta > 0):
        raise ParameterError("beta", f"expected a positive noise level, got {beta!r}")
    if n < 2 or not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ParameterError("noise", f"expected at least 2 samples at a positive rate, got n={n}, rate={rate_hz}")


def colored_noise(n: int, rate_hz: float, beta: float, rng: np.random.Generator, channels: int = 1,
                  lam: float = LAMBDA, corner_hz: float = CORNER_HZ) -> np.ndarray:
    """(n, channels) Gaussian noise whose one-sided PSD is :func:`spectrum` (unit^2 / Hz)."""
    _check(beta, n, rate_hz)
    f = np.fft.rfftfreq(n, d=1.0 / rate_hz)
    var = spectrum(f, beta, lam, corner_hz) * rate_hz * n / 2.0
    var[0] = 0.0
    coef = (rng.standard_normal((len(f), channels)) + 1j * rng.standard_normal((len(f), channels)))
    coef *= np.sqrt(var / 2.0)[:, None]
    if n % 2 == 0:  # the Nyquist bin is real
        coef[-1] = coef[-1].real * np.sqrt(2.0)
    return np.fft.irfft(coef, n=n, axis=0)


def perturb_poses(T: np.ndarray, jaw: np.ndarray, rate_hz: float, beta: float,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Add the noise to jaw-pivot poses (n, 4, 4) and a jaw angle (n,): 3 position channels (mm),
    a rotation vector applied on the left (degrees, board frame) and the jaw (degrees)."""
    n = len(jaw)
    noise = colored_noise(n, rate_hz, beta, rng, channels=7)
    out = np.array(T, dtype=float, copy=True)
    out[:, :3, 3] += noise[:, :3] * POSITION_UNIT_M
    out[:, :3, :3] = Rotation.from_rotvec(noise[:, 3:6] * ANGLE_UNIT_RAD).as_matrix() @ out[:, :3, :3]
    return out, np.asarray(jaw, dtype=float) + noise[:, 6] * ANGLE_UNIT_RAD
