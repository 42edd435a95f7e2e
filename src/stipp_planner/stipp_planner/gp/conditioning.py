r"""Conditioning guard of the exact GP: near-duplicate readings cannot blow up the posterior mean.

Booth & Carpin, Methods A (eq. 5): the posterior mean is :math:`m + k_\star^T A^{-1}(y - m)`.
Appending observation :math:`i` after the others (the Cholesky order) changes the mean at any
:math:`x` by

.. math::

    \Delta\mu(x) = \frac{c_i(x)\, e_i}{s_i + n_i}, \qquad
    |c_i(x)| \le \sigma \sqrt{s_i}, \qquad
    |\Delta\mu(x)| \le \underbrace{\frac{\sigma \sqrt{s_i}}{s_i + n_i}}_{a_i}\, |e_i|,

with :math:`s_i` the conditional variance of the field at :math:`x_i` given the earlier
observations, :math:`n_i` its noise variance, :math:`e_i` its innovation and :math:`\sigma^2`
the prior variance. A lone reading has :math:`s_i = \sigma^2`, so :math:`a_i \le 1`: it can only
pull the mean toward itself. A near-duplicate of an earlier reading has a tiny :math:`s_i`; with
a tiny noise variance too, :math:`a_i` is huge, and two contradicting readings 1e-4 apart with
noise 1e-12 made the mean -623 a few units away (issue 25).

Why a guard and not a noise floor: a floor that tames every such pair must be about 1e-2 of the
prior variance (measured: 1e-6 left an overshoot of 260 sigma, 1e-3 of 8 sigma for readings
+-sigma apart), which would coarsen every exact sensor's map; the guard touches only the
readings whose update is both amplified (:math:`a_i > 2`) and large
(:math:`a_i |e_i| > 2\sigma`: about a 2-sigma contradiction of what the earlier readings
imply), and raises just their noise variance to :math:`n_i' = \sqrt{s_i}\,|e_i| / 2 - s_i`,
so that the update moves the mean by at most :math:`2\sigma` anywhere. Readings that agree
within their noise are untouched, so are lone readings, however far from the prior mean (on
200 readings drawn from the prior at 1/3 of a length scale apart, noise 0.01: 2 % raised; a
step of 4 sigma let a stack of precise readings beside a contradicting one overshoot 5 sigma).
Each raised noise variance is counted
(:attr:`~stipp_planner.gp.posterior.SpatioTemporalGP.conditioning_raised`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_AMPLIFICATION", "MAX_MEAN_STEP", "raised_noise"]

#: An update may amplify its innovation at most this much before it is judged (a_i above).
MAX_AMPLIFICATION = 2.0
#: Largest move of the posterior mean one judged reading may cause [prior standard deviations].
MAX_MEAN_STEP = 2.0


def raised_noise(pivots: np.ndarray, standardized: np.ndarray, noise: np.ndarray,
                 outputscale: float) -> np.ndarray | None:
    r"""The noise variances the guard wants for a block of new readings, or None if all pass.

    Args:
        pivots: Diagonal of the new block's Cholesky factor :math:`L_S`, shape ``(k,)``:
            :math:`d_i^2 = s_i + n_i` [field units^2 under the root].
        standardized: The new readings' standardized innovations
            :math:`z_i = e_i / d_i` (the last ``k`` entries of :math:`L^{-1}(y - m)`), ``(k,)``.
        noise: Their noise variances as appended, shape ``(k,)`` [field units^2].
        outputscale: Prior variance :math:`\sigma^2` [field units^2].

    Returns:
        The raised noise variances, shape ``(k,)`` (unchanged where the reading passes), or
        ``None`` if no reading needs it.
    """
    d2 = pivots * pivots
    s = np.maximum(d2 - noise, 0.0)
    e = np.abs(standardized * pivots)
    sigma = float(np.sqrt(outputscale))
    amp = sigma * np.sqrt(s) / d2
    judged = (amp > MAX_AMPLIFICATION) & (amp * e > MAX_MEAN_STEP * sigma)
    if not np.any(judged):
        return None
    want = np.sqrt(s) * e / MAX_MEAN_STEP - s
    out = np.where(judged, np.maximum(want, noise), noise)
    return out if np.any(out > noise) else None  # rounding can leave a judged one as it was
