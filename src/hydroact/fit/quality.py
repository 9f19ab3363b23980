"""Fit quality per channel, the two-data-set consistency check, and validation on held-out data."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["STRONG_CORRELATION", "ChannelQuality", "Consistency", "channel_quality", "consistency_rows",
           "correlated_pairs"]

#: |correlation| of two estimates above which the fit names the pair: the data then fix mainly a
#: combination of the two, while the singular values of the Jacobian may still call every direction determined.
STRONG_CORRELATION = 0.95


@dataclass(frozen=True)
class ChannelQuality:
    """How well one simulated channel follows its measurement.

    ``nrmse`` is the RMS error over the measured range; ``fit_percent`` is
    ``100 (1 - |y - y_sim| / |y - mean(y)|)`` (100 = perfect, 0 = no better than the
    mean; the "fit" figure of MATLAB's ``compare``); ``rms`` is in SI units;
    ``sigma`` is the weight used (noise level or range) in SI units;
    ``autocorrelation`` is the lag-1 autocorrelation of the residuals (near 0 for
    white measurement noise, near 1 when the model misses a systematic effect).
    """

    set: str
    channel: str
    samples: int
    rms: float
    nrmse: float
    fit_percent: float
    sigma: float
    autocorrelation: float


def correlated_pairs(names: list[str], corr: np.ndarray,
                     threshold: float = STRONG_CORRELATION) -> list[tuple[str, str, float]]:
    """The pairs of estimates whose correlation exceeds ``threshold`` in magnitude, strongest first.

    Parameters
    ----------
    names : list of str
        Parameter names, in the order of the matrix.
    corr : ndarray, shape (n, n)
        Correlation matrix of the estimates (NaN for parameters without a standard error).
    threshold : float
        Magnitude above which a pair is named (default :data:`STRONG_CORRELATION`).

    Returns
    -------
    list of (str, str, float)
        ``(name_a, name_b, r)`` with ``a`` before ``b`` in ``names``.
    """
    c = np.asarray(corr, dtype=float)
    pairs = [(names[i], names[j], float(c[i, j])) for i in range(len(names)) for j in range(i + 1, len(names))
             if math.isfinite(c[i, j]) and abs(c[i, j]) > threshold]
    return sorted(pairs, key=lambda p: -abs(p[2]))


def channel_quality(set_label: str, channel: str, measured: np.ndarray, simulated: np.ndarray,
                    sigma: float) -> ChannelQuality:
    """Quality figures of one channel.

    Parameters
    ----------
    set_label : str
        Name of the data set.
    channel : str
        Channel name.
    measured, simulated : ndarray
        The two signals at the same sample times [SI].
    sigma : float
        The weight the channel was fitted with [SI].

    Returns
    -------
    ChannelQuality
    """
    err = simulated - measured
    rms = float(np.sqrt(np.mean(err**2)))
    span = float(np.ptp(measured))
    spread = float(np.linalg.norm(measured - measured.mean()))
    nrmse = rms / span if span > 0 else math.inf
    fit = 100.0 * (1.0 - float(np.linalg.norm(err)) / spread) if spread > 0 else -math.inf
    e = err - err.mean()
    den = float(e @ e)
    rho = float(e[1:] @ e[:-1]) / den if den > 0 else 0.0
    return ChannelQuality(set_label, channel, int(measured.size), rms, nrmse, fit, float(sigma), rho)


@dataclass(frozen=True)
class Consistency:
    """The paper's consistency check for one parameter fitted separately on two data sets.

    The two values agree when their difference lies within the 95 % interval of the
    difference, ``|a - b| <= t * sd(a - b)`` with ``var(a - b) = var a + var b - 2 cov(a, b)``
    (in the fitted coordinate: the logarithm for log-scaled parameters).
    """

    key: str
    set_a: str
    set_b: str
    value_a: float
    value_b: float
    z: float
    consistent: bool


def consistency_rows(names: list[str], keys: list[str], owners: list[int | None], labels: list[str],
                     values: np.ndarray, internal: np.ndarray, cov_internal: np.ndarray,
                     t_crit: float) -> list[Consistency]:
    """Pairwise consistency of every per-set parameter.

    Parameters
    ----------
    names : list of str
        Coordinate names.
    keys : list of str
        Configuration key of each coordinate.
    owners : list of int or None
        Set index of each coordinate (None when shared).
    labels : list of str
        Set labels.
    values : ndarray
        Parameter values [SI].
    internal : ndarray
        Internal coordinates (the fitted scale).
    cov_internal : ndarray
        Covariance of the internal coordinates.
    t_crit : float
        Two-sided 95 % quantile (Student t).

    Returns
    -------
    list of Consistency
    """
    rows: list[Consistency] = []
    per_set = [i for i, o in enumerate(owners) if o is not None]
    for ia, i in enumerate(per_set):
        for j in per_set[ia + 1:]:
            if keys[i] != keys[j]:
                continue
            var = cov_internal[i, i] + cov_internal[j, j] - 2.0 * cov_internal[i, j]
            d = internal[i] - internal[j]
            z = abs(d) / math.sqrt(var) if var > 0 else math.inf
            oa, ob = owners[i], owners[j]
            assert oa is not None and ob is not None
            rows.append(Consistency(keys[i], labels[oa], labels[ob], float(values[i]), float(values[j]), float(z),
                                    bool(z <= t_crit)))
    return rows
