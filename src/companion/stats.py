"""Verdicts on the paper's claims about Fig. 2b: effects, intervals, Holm, power.

A claim of Liu et al. (2021) about its transfer experiment (Sec. 4, Fig. 2b), such as
"fewer episodes on the worse arm than UCB", is tested on paired trials (common random
numbers: trial j of every method shares contexts and seeds) and reported as a
:class:`Claim`: an effect, its plain 95% interval, a two-sided p-value and one of
:data:`VERDICTS`, with the number of trials that would detect the observed effect at 80%
power.

How the verdict and Holm interact (one rule, applied by :func:`adjust`): the claims of
one figure are one family; their p-values are Holm-Bonferroni adjusted together, and a
claim *holds* (or is *refuted*) only if its Holm-adjusted p-value is below alpha = 0.05
and its estimate lies on the claimed (or the other) side of the threshold; otherwise it
is *not established*. The reported interval is the plain, unadjusted 95% one, so a claim
whose interval excludes zero can still be *not established* after Holm. The t tests and
:func:`sign_flip` reject at alpha exactly when their own interval excludes the threshold,
so for them a verdict never contradicts the interval: Holm only moves claims to *not
established*. The spread claim's interval is a t interval beside a permutation p-value,
and the two can disagree near the boundary (see :func:`spread_claim`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy import stats
from scipy.special import erfinv
from statsmodels.stats.multitest import multipletests
from statsmodels.stats.power import TTestPower

VERDICTS = ("holds", "refuted", "not established")
SIDES = ("<0", ">0")
"""the side of the threshold that a claim says its effect lies on"""
ALPHA = 0.05
"""two-sided level of every test and of the Holm family (the paper states none)"""
HALVES = (slice(0, None, 2), slice(1, None, 2))
"""two disjoint halves of the trials: the even-numbered and the odd-numbered ones"""


@dataclass(frozen=True)
class Claim:
    """One claim about a figure, tested over paired trials."""

    name: str
    """what the paper (or we) claim, e.g. "fewer episodes on the worse arm than plain UCB\""""
    statistic: str
    """human label of the effect, e.g. "share(Alg. 1) - share(UCB)\""""
    side: str
    """"<0" or ">0": the sign of effect - threshold that the claim asserts"""
    estimate: float
    lo: float
    """lower end of the plain (unadjusted) 95% interval; -inf if unbounded"""
    hi: float
    p_value: float
    """two-sided, unadjusted; NaN marks a claim that could not be tested"""
    trials: int
    """paired samples used"""
    test: str
    """"paired t", "one-sample t", "sign-flip permutation (exact)", ..."""
    holm_p: float = math.nan
    """Holm-adjusted p-value within the figure's family (set by :func:`adjust`)"""
    verdict: str = "not established"
    trials_needed: float | None = None
    """trials for 80% power at the observed effect (paired t approximation); None if 0"""
    unit: str = ""
    """unit of the estimate: "episodes", "share", "return", ..."""
    threshold: float = 0.0
    """the value the effect is compared with (0 for differences, e.g. 0.5 for closure)"""

    def __post_init__(self):
        _check_side(self.side)
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict={self.verdict!r} must be one of {VERDICTS}")


def _check_side(side: str) -> None:
    if side not in SIDES:
        raise ValueError(f"side={side!r} must be one of {SIDES}")


def _trials(x, name: str = "x", ndim: int = 1) -> np.ndarray:
    """``x`` as a float array with trials on axis 0: at least 2 of them, all finite."""
    x = np.asarray(x, dtype=float)
    if x.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s) (trials{', episodes' * (ndim == 2)}); "
                         f"got shape {x.shape}")
    if len(x) < 2:
        raise ValueError(f"{name} has {len(x)} trial(s); at least 2 are needed")
    bad = np.argwhere(~np.isfinite(x))
    if len(bad):
        raise ValueError(f"{name}[{', '.join(map(str, bad[0]))}]={x[tuple(bad[0])]} must be finite")
    return x


def _check_level(level: float) -> None:
    if not 0 < level < 1:
        raise ValueError(f"level={level} must be in (0, 1)")


def mean_ci(x, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and its Student-t ``level`` interval over independent trials (lo = hi = mean
    for one trial)."""
    _check_level(level)
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or len(x) == 0 or not np.isfinite(x).all():
        raise ValueError(f"x must be a non-empty 1-D array of finite values; got {x!r}")
    m = float(x.mean())
    if len(x) < 2:
        return m, m, m
    half = float(stats.t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return m, m - half, m + half


def verdict(lo: float, hi: float, side: str, threshold: float = 0.0) -> str:
    """The interval rule alone: *holds* if [lo, hi] lies on ``side`` of ``threshold``,
    *refuted* if on the other side, *not established* if it contains it (or is NaN)."""
    _check_side(side)
    below, above = hi < threshold, lo > threshold
    if below or above:
        return "holds" if below == (side == "<0") else "refuted"
    return "not established"


def trials_needed(diff, power: float = 0.8, alpha: float = ALPHA) -> float | None:
    """Smallest number of paired trials at which a two-sided paired t-test at ``alpha``
    detects the observed standardized effect d = mean(diff) / sd(diff) with ``power``.

    The power at n trials is statsmodels' ``TTestPower`` (exact noncentral t, df = n - 1,
    noncentrality d sqrt(n)); the search starts from the normal approximation
    n = ((z_{1-alpha/2} + z_power) / d)^2 (its root finder fails for large effects, so the
    integer n is searched here). None if the effect is 0 (to the rounding of the data); 2
    if diff has no spread; the normal approximation beyond 10^5 trials.
    """
    diff = _trials(diff, "diff")
    for label, v in (("power", power), ("alpha", alpha)):
        if not 0 < v < 1:
            raise ValueError(f"{label}={v} must be in (0, 1)")
    m, sd = float(diff.mean()), float(diff.std(ddof=1))
    if abs(m) <= 8 * np.finfo(float).eps * np.abs(diff).max():  # 0, or rounding of 0
        return None
    if sd == 0:
        return 2.0
    d = abs(m) / sd
    n = max(2, math.ceil(((stats.norm.ppf(1 - alpha / 2) + stats.norm.ppf(power)) / d) ** 2))
    if n > 10**5:
        return float(n)
    test = TTestPower()

    def reached(n: int) -> bool:
        return test.power(effect_size=d, nobs=n, alpha=alpha, alternative="two-sided") >= power

    while not reached(n):
        n += 1
    while n > 2 and reached(n - 1):
        n -= 1
    return float(n)


def paired_claim(name: str, statistic: str, diff, side: str, *, unit: str = "",
                 level: float = 0.95, test: str = "t", n_perm: int = 20000, seed: int = 0) -> Claim:
    """A claim on the per-trial differences ``diff`` (method - baseline, paired by trial):
    their mean, with ``test="t"`` the Student-t ``level`` interval and two-sided paired t
    p-value, with ``test="sign-flip"`` those of :func:`sign_flip` (for differences far
    from normal, e.g. episode counts censored at the horizon; ``n_perm``, ``seed``)."""
    if test == "t":
        return _t_claim(name, statistic, diff, side, 0.0, unit, level, "paired t")
    if test != "sign-flip":
        raise ValueError(f"test={test!r} must be 't' or 'sign-flip'")
    _check_side(side)
    diff = _trials(diff, "diff")
    p, lo, hi = sign_flip(diff, n_perm=n_perm, seed=seed, level=level)
    return _permutation_claim(name, statistic, side, diff, lo, hi, p, "sign-flip", n_perm, unit)


def _permutation_claim(name, statistic, side, diff, lo, hi, p, test, n_perm, unit) -> Claim:
    """A claim whose p-value is a permutation test's: its label says exact or random, and
    its trials needed are never below :data:`MIN_SIGN_FLIP`."""
    need = trials_needed(diff)
    label = "exact" if 2 ** len(diff) <= n_perm else f"{n_perm} random"
    return Claim(name, statistic, side, float(diff.mean()), lo, hi, p, len(diff),
                 f"{test} permutation ({label})", unit=unit,
                 trials_needed=None if need is None else max(need, float(MIN_SIGN_FLIP)))


def one_sample_claim(name: str, statistic: str, x, side: str, *, threshold: float = 0.0,
                     unit: str = "", level: float = 0.95) -> Claim:
    """A claim that the mean of ``x`` (one value per trial) lies on ``side`` of
    ``threshold``, e.g. closure fraction ">0" of 0.5: t interval of the mean, t p-value."""
    return _t_claim(name, statistic, x, side, float(threshold), unit, level, "one-sample t")


def _t_claim(name, statistic, x, side, threshold, unit, level, test) -> Claim:
    _check_side(side)
    x = _trials(x, "diff" if test == "paired t" else "x")
    m, lo, hi = mean_ci(x, level)
    if x.std(ddof=1) == 0:  # no spread: the t statistic is 0/0 or +-inf
        p = 1.0 if m == threshold else 0.0
    else:
        p = float(stats.ttest_1samp(x, threshold).pvalue)
    return Claim(name, statistic, side, m, lo, hi, p, len(x), test,
                 trials_needed=trials_needed(x - threshold), unit=unit, threshold=threshold)


MIN_SIGN_FLIP = math.ceil(math.log2(2 / ALPHA))
"""fewest trials at which an exact sign-flip p-value can be <= ALPHA (2 / 2^n): 6"""


def _signs(n: int, n_perm: int, seed: int) -> tuple[np.ndarray, int]:
    """All 2^n sign vectors (with s = 1) if 2^n <= n_perm, else n_perm seeded random
    ones; and c0, the count to add for the observed arrangement (0 exact, 1 random)."""
    if n_perm < 1:
        raise ValueError(f"n_perm={n_perm} must be >= 1")
    if 2**n <= n_perm:
        return 1 - 2 * ((np.arange(2**n)[:, None] >> np.arange(n)) & 1), 0
    return 1 - 2 * np.random.default_rng(seed).integers(0, 2, size=(n_perm, n)), 1


def sign_flip(d, *, n_perm: int = 20000, seed: int = 0, level: float = 0.95) -> tuple[float, float, float]:
    """Paired sign-flip permutation test of mean(d) = 0, and the interval that inverts it.

    All 2^n sign vectors when 2^n <= ``n_perm`` (exact: p = share of them whose
    |mean(s * d)| >= |mean(d)|), else ``n_perm`` seeded random ones with
    p = (1 + count) / (1 + n_perm). The interval is {delta: the test of d - delta has
    p > 1 - level}; on each side of mean(d) the p-value is monotone in delta, so each end
    is the k-th smallest of one threshold per sign vector (closed form below). It
    excludes 0 exactly when p <= 1 - level. With n <= 5 trials no sign-flip p-value
    reaches 0.05 and the interval is (-inf, inf).
    :returns: (two-sided p-value, lo, hi).
    """
    d = _trials(d, "d")
    _check_level(level)
    n, est = len(d), float(d.mean())
    S, c0 = _signs(n, n_perm, seed)
    count = np.sum(np.abs(S @ d) >= abs(d.sum()) - 1e-12 * np.abs(d).sum())
    p = float((c0 + count) / (c0 + len(S)))
    # d - delta is not rejected iff c0 + count(delta) > alpha N, i.e. count(delta) >= k
    k = math.floor((1 - level) * (c0 + len(S))) - c0 + 1
    # below est, with u = 1 / (est - delta): |s.(d - delta)| >= |1.(d - delta)|
    # <=> |g u + B| >= n, g = s.(d - est), B = s.1 <=> u >= (n - sign(g) B) / |g|
    g, B = S @ (d - est), S.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ends = []
        for sign in (1, -1):  # above est: the same with -B
            u = np.where(g != 0, (n - sign * np.sign(g) * B) / np.abs(g), np.inf)
            u = np.where(np.abs(B) == n, 0.0, u)  # s = +-1: counted at every delta
            u_k = 0.0 if k <= 0 else (np.sort(u)[k - 1] if k <= len(u) else np.inf)
            ends.append(est - sign / u_k if u_k > 0 else -sign * np.inf)
    return p, float(ends[0]), float(ends[1])


def variability(curves) -> np.ndarray:
    """Per trial, the RMS deviation of its curve from the mean of the other trials' curves.

    :param curves: (trials, episodes) smoothed return curves of one method.
    """
    curves = _trials(curves, "curves", ndim=2)
    n = len(curves)
    loo = (curves.sum(axis=0) - curves) / (n - 1)  # leave-one-out mean curve
    return np.sqrt(((curves - loo) ** 2).mean(axis=1))


def swap_test(a, b, *, n_perm: int = 20000, seed: int = 0) -> float:
    """Two-sided paired permutation p-value of mean(variability(a) - variability(b)).

    The pair of curves of a trial is the unit: a sign vector s swaps the two methods'
    curves in the trials with s_j = -1, and the statistic is recomputed on the swapped
    curves (all 2^n swaps, or ``n_perm`` seeded random ones as in :func:`sign_flip`).
    Each method's curves are first centred on its own mean curve, so a difference of the
    mean curves is not read as one of variability. Recomputing (rather than flipping the
    signs of the per-trial differences) keeps the test valid although the leave-one-out
    means couple the trials: on null curves smoothed over 20 of 300 episodes, 12 trials,
    its rejection rate at 0.05 was 0.057 (flipping the differences: 0.067; 1,500 runs).
    """
    a, b = _trials(a, "a", ndim=2), _trials(b, "b", ndim=2)
    if a.shape != b.shape:
        raise ValueError(f"a.shape={a.shape} must equal b.shape={b.shape} (paired trials)")
    (n, E), j = a.shape, np.arange(len(a))
    S, c0 = _signs(n, n_perm, seed)
    X = np.concatenate([a - a.mean(axis=0), b - b.mean(axis=0)])
    G = X @ X.T  # every curve's inner product with every other: the statistic needs no more

    def rms(rows):  # per swap and trial: |n x_j - T|^2 = n^2 |x_j|^2 - 2n x_j.T + |T|^2
        pick = np.zeros((len(rows), 2 * n))
        np.put_along_axis(pick, rows, 1.0, axis=1)
        xT = np.take_along_axis(pick @ G, rows, axis=1)  # x_j . T, T = sum of the chosen curves
        sq = n**2 * np.diag(G)[rows] - 2 * n * xT + xT.sum(axis=1, keepdims=True)
        return np.sqrt(np.maximum(sq, 0.0) / ((n - 1) ** 2 * E))

    T = (rms(np.where(S > 0, j, j + n)) - rms(np.where(S > 0, j + n, j))).mean(axis=1)
    obs = float((variability(a) - variability(b)).mean())
    count = np.sum(np.abs(T) >= abs(obs) - 1e-12 * np.abs(T).max())
    return float((c0 + count) / (c0 + len(S)))


def spread_claim(name: str, statistic: str, a, b, side: str, *, unit: str = "",
                 n_perm: int = 20000, seed: int = 0, level: float = 0.95) -> Claim:
    """A claim on the trial-to-trial variability of two methods' curves (fit for 10-30 trials).

    Effect: mean over trials of variability(a) - variability(b) (:func:`variability`).
    p-value: the paired permutation test :func:`swap_test`. Interval: Student t on the
    per-trial differences (it ignores the slight coupling of the trials, so it can be a
    little narrow; the verdict follows the permutation p-value). Trials needed: the
    paired t approximation, at least :data:`MIN_SIGN_FLIP`.
    :param a, b: (trials, episodes) smoothed return curves, paired by trial.
    """
    _check_side(side)
    p = swap_test(a, b, n_perm=n_perm, seed=seed)
    diff = variability(a) - variability(b)
    _, lo, hi = mean_ci(diff, level)
    return _permutation_claim(name, statistic, side, diff, lo, hi, p, "paired", n_perm, unit)


def holm(p_values) -> np.ndarray:
    """Holm-Bonferroni adjusted p-values, in the input's order: the i-th smallest p is
    multiplied by (m - i + 1), then made non-decreasing in that order and capped at 1."""
    p = np.asarray(p_values, dtype=float).ravel()
    for i, v in enumerate(p):
        if not 0 <= v <= 1:
            raise ValueError(f"p_values[{i}]={v} must be in [0, 1]")
    return multipletests(p, method="holm")[1] if len(p) else p


def adjust(claims: Sequence[Claim], alpha: float = ALPHA) -> list[Claim]:
    """One figure's claims with ``holm_p`` and ``verdict`` filled (the rule of the module
    docstring). Claims with a NaN p-value are untested: left out of the family, *not
    established*, holm_p NaN."""
    names = [c.name for c in claims]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise ValueError(f"claim names {dup} are repeated; one figure's claims need distinct names")
    tested = [i for i, c in enumerate(claims) if not math.isnan(c.p_value)]
    adjusted = dict(zip(tested, holm([claims[i].p_value for i in tested])))
    out = []
    for i, c in enumerate(claims):
        hp = float(adjusted.get(i, math.nan))
        v = "not established"
        if hp < alpha and c.estimate != c.threshold:
            v = "holds" if (c.estimate < c.threshold) == (c.side == "<0") else "refuted"
        out.append(replace(c, holm_p=hp, verdict=v))
    return out


Build = Callable[[slice], "Claim | Sequence[Claim]"]
"""builds one claim, or one figure's claims, from the trials that a slice selects"""


def halves(build: Build) -> tuple[Claim, Claim] | tuple[list[Claim], list[Claim]]:
    """The claims built on trials [0::2] and on trials [1::2], each half adjusted as its
    own family: two claims if ``build`` returns one, else two lists.

    :param build: e.g. ``lambda t: paired_claim(name, stat, diff[t], "<0")``, or a
        function building all of one figure's claims from the trials ``t``.
    """
    out = []
    for half in HALVES:
        built = build(half)
        out.append(adjust([built])[0] if isinstance(built, Claim) else adjust(built))
    return out[0], out[1]


def halves_agree(build: Build) -> bool | list[bool]:
    """Whether the verdict is the same on the two disjoint halves of the trials
    (:func:`halves`): one bool if ``build`` returns one claim, else one per claim."""
    first, second = halves(build)
    if isinstance(first, Claim):
        return first.verdict == second.verdict
    return [a.verdict == b.verdict for a, b in zip(first, second)]


def window_share(arms, best_arm: int, window: int) -> np.ndarray:
    """Per trial and per window of ``window`` consecutive episodes, the share of episodes
    on an arm other than ``best_arm``; a last, shorter window keeps what remains.

    :param arms: (trials, episodes) arm chosen in each episode.
    :returns: (trials, ceil(episodes / window)).
    """
    arms = np.asarray(arms)
    if arms.ndim != 2:
        raise ValueError(f"arms must have 2 dimensions (trials, episodes); got shape {arms.shape}")
    if int(window) != window or window < 1:
        raise ValueError(f"window={window} must be an integer >= 1")
    E = arms.shape[1]
    worse = arms != best_arm
    return np.stack([worse[:, s:s + window].mean(axis=1) for s in range(0, E, int(window))], axis=1)


# ---------------------------------------------------------------------------------------
# Reports: a table for the book, a JSON for --json, Markdown sentences


def adjusted(claims: Sequence[Claim]) -> Sequence[Claim]:
    """``claims`` as they are, after checking that each testable one went through :func:`adjust`."""
    for c in claims:
        if math.isnan(c.holm_p) and not math.isnan(c.p_value):
            raise ValueError(f"claim {c.name!r} has no Holm p-value: pass the figure's claims "
                             "through adjust() first")
    return claims


def _json_safe(v):
    if isinstance(v, float | np.floating):
        return float(v) if math.isfinite(v) else None
    return int(v) if isinstance(v, np.integer) else v


def to_json(claims: Sequence[Claim]) -> list[dict]:
    """One dict per claim (every :class:`Claim` field); NaN and +-inf become None."""
    return [{k: _json_safe(v) for k, v in asdict(c).items()} for c in adjusted(claims)]


def stratified_mean(returns, p, level: float = 0.95) -> dict[str, float]:
    """Stratified mixed value of returns (n_contexts, n) weighted by ``p``, with its
    normal ``level`` interval: ``value``, ``lo``, ``hi``, ``se``, ``n`` per context."""
    r, w = np.asarray(returns, float), np.asarray(p, float)
    if r.ndim != 2 or r.shape[0] != len(w) or r.shape[1] < 2:
        raise ValueError(f"returns must have shape ({len(w)}, n >= 2), got {r.shape}")
    v = float(w @ r.mean(axis=1))
    se = float(np.sqrt(np.sum(w ** 2 * r.var(axis=1, ddof=1) / r.shape[1])))
    z = float(np.sqrt(2) * erfinv(level))   # the normal quantile at 1/2 + level/2
    return {"value": v, "lo": v - z * se, "hi": v + z * se, "se": se, "n": int(r.shape[1]),
            **{f"U={u}": float(m) for u, m in enumerate(r.mean(axis=1))}}
