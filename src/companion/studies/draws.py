"""Draws: the racing chain rerun under several pipeline seeds, and what survives them.

A draw is one run of the whole racing chain (experts, tau_D, basis policies, Table 2, the
oracle and the learner's ceiling, the transfer trials) under one pipeline seed
(:class:`companion.pipeline.profiles.Config`). PPO amplifies the last bit of rounding, so
another seed, or another CPU, is another draw; a result of the method holds across draws,
a result of one draw need not. :func:`draw` summarises one draw (every stage is cached
under its seed, so a second call only loads); :func:`pooled` sets the draws side by side.

Pooling treats the draw as the unit. The trials of one draw share its experts and basis
policies, so they are not independent across draws: each draw contributes one number per
claim (its mean over its trials, the estimate it reports), and the pooled test is a
one-sample t test of those numbers against the claim's threshold (the summary-statistics
approach to trials nested in draws), by the same rules as within a draw
(:func:`companion.stats.one_sample_claim`, then :func:`companion.stats.adjust`: Holm over
the claims, through statsmodels' ``multipletests``); the counts of draws in which a claim
holds, is not established and is refuted on its own trials are given beside it.

Beside that verdict, and not in place of it, each pooled claim carries the spread between
draws (:func:`heterogeneity`): the standard deviation of the draws' estimates, Higgins'
I-squared (the share of that spread beyond what each draw's own trials can tell, from each
draw's within-draw standard error, :func:`within_se`) and a DerSimonian-Laird
random-effects estimate with its interval (statsmodels' ``combine_effects``).
:func:`check_pooled` recomputes every pooled number from the draws by another route, so
that the chapter's asserts fail on a pooled block or draws file that does not add up.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats as sps
from statsmodels.stats.meta_analysis import combine_effects

from companion import stats
from companion.paper import PAPER_TABLE2
from companion.pipeline import artifacts, numerics, profiles
from companion.pipeline.artifacts import REPO
from companion.racing import experts, oracle
from companion.racing.results import family, headline, run_experiment
from companion.racing.table2 import table2
from companion.studies import readings

@dataclass(frozen=True)
class DrawsBudget:
    """The draws the book sets side by side under one profile."""

    seeds: tuple[int, ...]
    """the pipeline seeds (0 is the draw the rest of the book shows)"""
    live: bool
    """computed when the chapter runs (else read from ``results/draws-<profile>-<machine>.json``,
    which ``make draws`` writes: a full draw takes about eight minutes here)"""


BUDGETS = {"ci": DrawsBudget(seeds=(0, 1, 2), live=True), "full": DrawsBudget(seeds=(0, 1, 2, 3, 4), live=False)}

READINGS = {"experts": "expert_value", "clones": "true_value"}
"""the two readings of Table 2's true value: the experts run without their context (the
paper's) and their clones, the basis policies the learner deploys"""


CODE_MODULES = ("companion.racing.experts", "companion.racing.table2", "companion.racing.results")
"""the modules whose import closure is the code a draw runs"""


def code() -> str:
    """One digest of the code a draw runs (:data:`CODE_MODULES` and every package module
    they import, :func:`companion.pipeline.artifacts.code_key`), the same on every machine
    (no numerics in it: :func:`companion.pipeline.artifacts.digest`). A draws file made on
    another machine cannot be checked against this build by its numbers (other kernels,
    other numbers), so it carries this digest instead; the reference files carry it too."""
    keys: dict[str, str] = {}
    for m in CODE_MODULES:
        keys |= artifacts.code_key(m)
    return artifacts.digest(keys)


def machine(fingerprint: dict | None = None) -> str:
    """The numerics kind of a fingerprint (this process's by default), as a results file
    names it (:func:`companion.pipeline.numerics.kind`), e.g. ``AuthenticAMD-avx2``."""
    return numerics.kind(fingerprint)


def trap(t, reading: str) -> bool:
    """The paper's trap in one reading of Table 2: the arm whose records look best is not
    the arm with the highest true value."""
    return int(np.argmax(t.empirical_mean)) != int(np.argmax(getattr(t, READINGS[reading])))


def draw(config: profiles.Config) -> dict:
    """One draw's summary: its experts (accepted or not, and after how many runs), Table 2
    in both readings, the trap in each, the oracle and the reference line, and the
    headline results with every claim (:func:`companion.racing.results.headline`)."""
    bundle = experts.expert_bundle(config)
    t = table2(config)
    result = run_experiment(config, sensitivity_study=False)
    candidates = oracle.oracle_candidates(config)
    return {"seed": config.seed, "profile": config.profile, "numerics": numerics.fingerprint(), "code": code(),
            "experts": {str(u): {"accepted": bundle.accepted(u), "runs_needed": bundle.runs_needed(u),
                                 "own_track_return": bundle.report[u]["mean_return"],
                                 "reference": bundle.report[u]["reference"],
                                 "finish_rate": bundle.report[u]["finish_rate"]} for u in (0, 1)},
            "trap": {r: trap(t, r) for r in READINGS},
            "reference_line": {"name": result.line_name, "value": result.line},
            "oracle": {"candidates": {n: float(v) for n, v in candidates["value"].items()},
                       "chosen": str(candidates.index[candidates["chosen"]][0])},
            "headline": headline(t, result),
            "readings": {c["name"]: {k: v for k, v in c.items() if k != "name"}
                         for c in stats.to_json(readings.claims(result))}}


def draws(config: profiles.Config, seeds: Sequence[int] = (0, 1, 2, 3, 4)) -> list[dict]:
    """:func:`draw` for each pipeline seed, one after the other (each draw's stages use the
    machine's processes), or as tasks of the dask.distributed ``scheduler``."""
    configs = [config.replace(seed=int(s)) for s in seeds]
    if not configs:
        raise ValueError("seeds is empty: give at least one pipeline seed")
    if config.scheduler:
        from dask.distributed import Client

        with Client(config.scheduler) as client:   # each draw on a worker, its stages in one process
            return client.gather([client.submit(draw, c.replace(progress=False, scheduler=None, jobs=1), pure=False)
                                  for c in configs])
    return [draw(c) for c in configs]


def results_folder(config: profiles.Config) -> Path:
    """The folder of results files: ``config.results`` if set, else ``results/`` in the
    repository."""
    return Path(config.results) if config.results else REPO / "results"


def live(config: profiles.Config) -> bool:
    """Whether the draws chapter computes its draws (else it reads them from a file):
    ``config.draws`` if set (``live`` or ``files``), else the profile's budget."""
    return config.budget(BUDGETS).live if config.draws is None else config.draws == "live"


def file(config: profiles.Config, fingerprint: dict | None = None) -> Path:
    """``results/draws-<profile>-<kind>.json``: the draws made under the numerics kind of
    ``fingerprint`` (:func:`machine`; this machine's by default)."""
    return results_folder(config) / f"draws-{config.profile}-{machine(fingerprint)}.json"


def files(config: profiles.Config) -> list[Path]:
    """Every draws file of the profile, one per numerics kind."""
    return sorted(results_folder(config).glob(f"draws-{config.profile}-*.json"))


def read(path: Path) -> tuple[dict | None, str | None]:
    """A draws file's document, or None and why it cannot be used (unreadable, not JSON,
    or without the fields a draws file has)."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        return None, f"`{Path(path).name}` cannot be read ({type(e).__name__}: {str(e)[:80]})"
    draws_ = doc.get("draws") if isinstance(doc, dict) else None
    if not isinstance(draws_, list) or not draws_ or not all(
            isinstance(d, dict) and {"seed", "numerics", "headline"} <= set(d) for d in draws_):
        return None, f"`{Path(path).name}` is not a draws file (no list of draws with seed, numerics and headline)"
    return doc, None


def file_code(doc: dict) -> str | None:
    """The code digest (:func:`code`) a draws file was made by: its draws' one digest, or
    None where they have none or disagree."""
    found = {d.get("code") for d in doc["draws"]}
    return found.pop() if len(found) == 1 else None


SOURCES = ("computed", "file", "other machine", "stale", "damaged", "missing")
"""where the draws chapter's draws come from (:func:`for_book`); the first three are shown"""


def for_book(config: profiles.Config) -> dict:
    """The draws of the profile's :data:`BUDGETS`, as the draws chapter shows them:
    ``{"source", "why", "summaries", "pooled", "provenance", "path", "fresh"}``. ``source``
    (one of :data:`SOURCES`) says where they come from, and ``why`` says it in a sentence:

    - ``"computed"``: live draws, computed as the chapter runs (cached stages);
    - ``"file"``: the file of this build's numerics identity
      (:func:`companion.pipeline.numerics.identity`), made by this build's code
      (:func:`code`), whose draw at this build's pipeline seed is this build's draw
      (:func:`companion.pipeline.numerics.disagreement`: equal to nine digits). Without a
      draw at this seed, this build's draw is one more beside them (``fresh``);
    - ``"other machine"``: no file of this identity, but one of another made by this
      build's code. Other kernels train other experts, so its draws are shown as that
      machine's and this build's own draw (``fresh``) is one more beside them;
    - ``"stale"``: the file that would be shown was made by other code, or its draw at this
      seed differs from this build's; ``"damaged"``: that file cannot be read;
      ``"missing"``: there is none. None of these is shown, and ``why`` names the file,
      the reason and the remedy (``make draws``)."""
    b = config.budget(BUDGETS)
    if live(config):
        summaries = draws(config, b.seeds)
        return {"source": "computed", "why": "computed as this page ran (their stages cached)",
                "summaries": summaries, "pooled": pooled(summaries), "provenance": None}

    def hidden(source: str, path: Path, why: str, doc: dict | None = None) -> dict:
        return {"source": source, "why": why, "summaries": [], "pooled": None,
                "provenance": (doc or {}).get("provenance"), "path": str(path)}

    mine = file(config)
    found = files(config)
    if not found:
        return hidden("missing", mine, f"no draws file of this profile exists (`{mine.name}` for this "
                                       "machine): run `make draws`")
    fresh = draw(config)
    docs = {p: read(p) for p in found}
    if mine in docs and docs[mine][0] is None:
        return hidden("damaged", mine, f"{docs[mine][1]}: run `make draws` to write it anew")
    ident = numerics.identity(fresh["numerics"])
    same_kind = [p for p, (d, _) in docs.items() if d is not None
                 and all(numerics.identity(x["numerics"]) == ident for x in d["draws"])]
    if same_kind:
        p = mine if mine in same_kind else same_kind[0]
        doc = docs[p][0]
        made = file_code(doc)
        if made != fresh["code"]:
            return hidden("stale", p, f"`{p.name}` was made by other code (digest {made}; this build "
                                      f"runs {fresh['code']}): run `make draws`", doc)
        at = [d for d in doc["draws"] if d["seed"] == config.seed]
        if at:
            differs = numerics.disagreement(at[0]["headline"], fresh["headline"], "headline")
            if differs:
                return hidden("stale", p, f"`{p.name}`'s draw at pipeline seed {config.seed} is not "
                                          f"this build's ({differs}): run `make draws`", doc)
        return {"source": "file", "summaries": doc["draws"], "pooled": pooled(doc["draws"]),
                "why": f"read from `{p.name}`, " + (
                    "whose draw at this page's pipeline seed equals this build's" if at else
                    f"which has no draw at this page's pipeline seed ({config.seed}): this build's "
                    "own draw is one more, in the last row of the first table, and is not pooled"),
                "provenance": doc.get("provenance"), "path": str(p), "fresh": None if at else fresh}
    usable = [(p, d) for p, (d, _) in docs.items() if d is not None]
    same_code = [(p, d) for p, d in usable if file_code(d) == fresh["code"]]
    if not same_code:
        p, doc = (usable[-1] if usable else (found[-1], None))
        why = (f"`{p.name}`, of another numerics kind, was made by other code (digest "
               f"{file_code(doc)}; this build runs {fresh['code']})" if doc else docs[p][1])
        return hidden("stale" if doc else "damaged", p, f"{why}; this machine ({machine()}) has no "
                                                        f"file of its own: run `make draws`", doc)
    p, doc = max(same_code, key=lambda pd: pd[1].get("provenance", {}).get("date", ""))
    there = machine(doc["draws"][0]["numerics"])
    return {"source": "other machine", "summaries": doc["draws"], "pooled": pooled(doc["draws"]),
            "why": f"read from `{p.name}`, made by this build's code under other numerics ({there}; "
                   f"this build runs {machine()}). Other kernels train other experts, so this build's "
                   "own draw is one more draw, in the last row of the first table, and is not pooled "
                   "with them",
            "provenance": doc.get("provenance"), "path": str(p), "fresh": fresh}


def _over_draws(name: str, first: dict, x: np.ndarray) -> stats.Claim:
    """Claim ``name`` tested on its per-draw estimates ``x`` (the draw as the unit) by the
    within-draw rule :func:`companion.stats.one_sample_claim`; one draw is untested."""
    threshold = first.get("threshold", 0.0)
    if len(x) < 2:
        return stats.Claim(name, first["statistic"], first["side"], float(x[0]), float(x[0]), float(x[0]),
                           math.nan, 1, "one-sample t", unit=first.get("unit", ""), threshold=threshold)
    return stats.one_sample_claim(name, first["statistic"], x, first["side"], threshold=threshold,
                                  unit=first.get("unit", ""))


def _draws_needed(estimates: Sequence[float], threshold: float, alpha: float) -> float | None:
    """Draws at which the test over draws has 80% power at the observed effect, at the level
    ``alpha`` (the list's Bonferroni level: Holm establishes any claim whose p reaches it,
    so this many draws suffice whatever the others show); None for one draw or no effect."""
    x = np.asarray(estimates, float) - threshold
    return None if len(x) < 2 else stats.trials_needed(x, alpha=alpha)


def settle(claim: dict) -> tuple[str, float] | None:
    """For a claim pooled over draws and not established (an entry of :func:`pooled`):
    ``("establish", n)`` if its observed effect lies on the claim's side of the threshold,
    ``("refute", n)`` if on the other, n the draws at which the test over draws has 80%
    power at that effect; None if the claim is settled or has no effect to detect."""
    n = claim.get("draws_needed")
    if claim["verdict"] != "not established" or n is None:
        return None
    above = claim["estimate"] > claim.get("threshold", 0.0)
    return ("establish" if above == (claim["side"] == ">0") else "refute"), float(n)


def pool_claims(per: dict[str, list[dict]], list_of, alpha: float = stats.ALPHA) -> dict[str, dict]:
    """Each claim of ``per`` (name -> its JSON form in every draw) pooled with the draw as
    the unit, Holm within the lists that ``list_of(name)`` names: estimate, 95% t interval
    over draws, p, Holm p, verdict, the per-draw estimates, intervals and verdicts, the
    draws in which it holds, is not established and is refuted (``holds_in``,
    ``unsettled_in``, ``refuted_in``), each draw's within-draw standard error
    (``within_se``, :func:`within_se`), the spread between draws (the keys of
    :data:`HETEROGENEITY`, :func:`heterogeneity`), and ``draws_needed``, the size of a
    future study (:func:`_draws_needed`; not a verdict)."""
    over = [_over_draws(name, cs[0], np.array([c["estimate"] for c in cs], float)) for name, cs in per.items()]
    lists = list(dict.fromkeys(list_of(name) for name in per))
    tested = [c for f in lists for c in stats.adjust([c for c in over if list_of(c.name) == f], alpha)]
    claims = {}
    for c in tested:
        cs = per[c.name]
        verdicts = [x["verdict"] for x in cs]
        ses = [within_se(x) for x in cs]
        claims[c.name] = {"list": list_of(c.name), "statistic": c.statistic, "unit": c.unit, "side": c.side,
                          "threshold": c.threshold, "estimate": c.estimate, "lo": c.lo, "hi": c.hi,
                          "p_value": c.p_value, "holm_p": c.holm_p, "verdict": c.verdict, "draws": len(cs),
                          "per_draw": [x["estimate"] for x in cs], "within_draw": [(x["lo"], x["hi"]) for x in cs],
                          "verdicts": verdicts, "holds_in": verdicts.count("holds"),
                          "unsettled_in": verdicts.count("not established"), "refuted_in": verdicts.count("refuted"),
                          "within_se": ses, **heterogeneity([x["estimate"] for x in cs], ses, alpha),
                          "draws_needed": _draws_needed([x["estimate"] for x in cs], c.threshold,
                                                        alpha / sum(list_of(m) == list_of(c.name) for m in per))}
    return claims


def within_se(claim: dict, level: float = 0.95) -> float | None:
    """The within-draw standard error of one draw's estimate (a claim's JSON form in that
    draw: ``lo``, ``hi``, ``trials``), from its ``level`` interval: (hi - lo) / (2 t), t the
    Student quantile at trials - 1 degrees of freedom. Exact for the t intervals (paired and
    one-sample t, and the spread claims' t interval); for a sign-flip interval it is the
    standard error of the t interval of the same width. None where there is none to take:
    an interval unbounded or missing (None, as JSON writes an infinite bound), of no width
    (every trial the same difference), or fewer than two trials."""
    lo, hi, n = claim.get("lo"), claim.get("hi"), claim.get("trials") or 0
    if lo is None or hi is None or n < 2 or not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return None
    return float((hi - lo) / (2 * sps.t.ppf(0.5 + level / 2, n - 1)))


HETEROGENEITY = ("between_sd", "se_draws", "q", "i2", "tau2", "re_estimate", "re_lo", "re_hi")
"""the keys :func:`heterogeneity` adds to each pooled claim"""


def heterogeneity(estimates: Sequence[float], ses: Sequence[float | None], alpha: float = stats.ALPHA) -> dict:
    """How far the draws disagree, from each draw's estimate and within-draw standard error
    (:func:`within_se`; None where it has none): ``between_sd``, the standard deviation of
    the estimates over all draws (None for one draw); and over the ``se_draws`` draws with a
    standard error, Cochran's ``q``, Higgins' ``i2`` = max(0, (Q - df) / Q), the
    DerSimonian-Laird between-draw variance ``tau2`` (truncated at 0) and the random-effects
    estimate ``re_estimate`` with its normal ``1 - alpha`` interval (``re_lo``, ``re_hi``),
    through statsmodels' ``combine_effects(method_re="dl")``; these None with fewer than two
    such draws. A secondary reading beside the verdict over draws, which stays the one-sample
    t over the draws' estimates."""
    x = np.asarray(estimates, float)
    out = dict.fromkeys(HETEROGENEITY)
    out["between_sd"] = float(x.std(ddof=1)) if len(x) > 1 else None
    keep = [i for i, se in enumerate(ses) if se is not None and se > 0]
    out["se_draws"] = len(keep)
    if len(keep) < 2:
        return out
    eff, var = x[keep], np.asarray([ses[i] for i in keep], float) ** 2
    with np.errstate(invalid="ignore"):   # a negative tau2 leaves statsmodels' RE columns NaN
        r = combine_effects(eff, var, method_re="dl", use_t=False, alpha=alpha)
        fe, re = r.conf_int(alpha=alpha, use_t=False)[:2]
    q = float(r.q)
    negative = r.tau2 <= 0   # statsmodels does not truncate DL's moment estimate at 0: then RE is FE
    out |= {"q": q, "i2": max(0.0, (q - (len(keep) - 1)) / q) if q > 0 else 0.0,
            "tau2": 0.0 if negative else float(r.tau2),
            "re_estimate": float(r.mean_effect_fe if negative else r.mean_effect_re),
            "re_lo": float((fe if negative else re)[0]), "re_hi": float((fe if negative else re)[1])}
    return out


def by_draw(summaries: Sequence[dict], part: str = "headline") -> dict[str, list[dict]]:
    """Each claim's JSON form in every draw, name -> list in the summaries' order: the
    headline claims (``part="headline"``) or the other readings (``"readings"``)."""
    get = (lambda s: s["headline"]["claims"]) if part == "headline" else (lambda s: s[part])
    return {name: [get(s)[name] for s in summaries] for name in get(summaries[0])}


def pooled_readings(summaries: Sequence[dict], alpha: float = stats.ALPHA) -> dict[str, dict] | None:
    """:mod:`companion.studies.readings`' claims pooled over the draws as :func:`pooled`
    pools chapter 07's (one Holm list); None if a summary predates them (a draws file
    written before they existed: ``make draws`` adds them)."""
    if not summaries or any("readings" not in s for s in summaries):
        return None
    return pool_claims(by_draw(summaries, "readings"), lambda name: readings.LIST, alpha)


def pooled(summaries: Sequence[dict], alpha: float = stats.ALPHA) -> dict:
    """The draws side by side: Table 2 per reading (mean and spread of each value over the
    draws, beside the paper's), the trap's count, the experts' acceptance, and every claim
    pooled with the draw as the unit (estimate, 95% t interval over draws, Holm-adjusted
    p within its list of :data:`companion.racing.results.FAMILIES`, verdict:
    :func:`companion.stats.adjust`) with the numbers of draws in which it holds, is not
    established and is refuted on its own, the spread between draws (I-squared and a
    DerSimonian-Laird estimate beside the verdict, :func:`heterogeneity`), and
    ``draws_needed``, the size of a future study: the draws at which the test over draws
    would detect the observed effect with 80% power at its list's Bonferroni level
    (:func:`_draws_needed`)."""
    if not summaries:
        raise ValueError("no draws to pool")
    n = len(summaries)
    table = {}
    for k in range(len(PAPER_TABLE2["empirical_mean"])):
        arm = f"mu_{k}"
        rows = [s["headline"]["table2"][arm] for s in summaries]
        for key, paper in (("E[V|mu_k]", PAPER_TABLE2["empirical_mean"][k]),
                           ("E[V|do(expert)]", PAPER_TABLE2["true_value"][k]),
                           ("E[V|do(mu_k)]", PAPER_TABLE2["true_value"][k]),
                           ("l_k", PAPER_TABLE2["lower"][k]), ("h_k eq. (4)", PAPER_TABLE2["upper"][k])):
            v = np.array([r[key] for r in rows])
            table[f"{arm} {key}"] = {"per_draw": v.tolist(), "mean": float(v.mean()), "median": float(np.median(v)),
                                     "sd": float(v.std(ddof=1)) if n > 1 else 0.0, "paper": float(paper)}
    claims = pool_claims(by_draw(summaries), family, alpha)
    return {"draws": n, "seeds": [s["seed"] for s in summaries], "profile": summaries[0]["profile"],
            "table2": table, "trap": {r: sum(s["trap"][r] for s in summaries) for r in READINGS},
            "trap_with_accepted_experts": {r: sum(s["trap"][r] for s in summaries
                                               if all(e["accepted"] for e in s["experts"].values()))
                                           for r in READINGS},
            "accepted": sum(all(e["accepted"] for e in s["experts"].values()) for s in summaries),
            "claims": claims}


def _close(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return math.isclose(float(a), float(b), rel_tol=1e-7, abs_tol=1e-12) or (math.isnan(a) and math.isnan(b))


def _holm(p: dict[str, float]) -> dict[str, float]:
    """Holm's adjusted p-values by hand: the i-th smallest of m times (m - i), made
    non-decreasing in that order and capped at 1."""
    out, top = {}, 0.0
    for i, (name, v) in enumerate(sorted(p.items(), key=lambda kv: kv[1])):
        top = max(top, min(1.0, (len(p) - i) * v))
        out[name] = top
    return out


def _check_draw(name: str, seed, c: dict) -> None:
    """One draw's claim against itself: its estimate inside its own interval, its verdict on
    the side its estimate lies."""
    est, lo, hi, t = c["estimate"], c.get("lo"), c.get("hi"), c.get("threshold", 0.0)
    tol = 1e-9 * max(1.0, abs(est))
    if (lo is not None and est < lo - tol) or (hi is not None and est > hi + tol):
        raise AssertionError(f"{name}, draw {seed}: its estimate {est} lies outside its own interval [{lo}, {hi}]")
    on_side = (est < t) if c["side"] == "<0" else (est > t)
    if c["verdict"] not in stats.VERDICTS or (c["verdict"] == "holds" and not on_side) or (
            c["verdict"] == "refuted" and (on_side or est == t)):
        raise AssertionError(f"{name}, draw {seed}: verdict {c['verdict']!r} with estimate {est} "
                             f"(side {c['side']} of {t})")


def check_claims(claims: dict[str, dict], per: dict[str, list[dict]], seeds: Sequence,
                 alpha: float = stats.ALPHA) -> None:
    """Claims pooled over draws (:func:`pool_claims`'s ``claims``) against the draws' own
    claims ``per`` (name -> its JSON form in each draw, in the order of ``seeds``), every
    number recomputed by another route: each draw's estimate inside its own interval and
    its verdict on its estimate's side; the per-draw estimates and verdicts and the three
    counts; the pooled mean and its 95% interval (scipy's t quantile), its p (scipy's
    ``ttest_1samp``), Holm by hand within each list and the verdict that follows; the
    between-draw sd, and I-squared and the DerSimonian-Laird estimate and interval by
    their formulas (not statsmodels). Raises AssertionError naming the first that fails."""
    if set(claims) != set(per):
        raise AssertionError(f"pooled claims {sorted(claims)} are not the draws' {sorted(per)}")
    p = {}
    for name, c in claims.items():
        cs = per[name]
        for seed, x in zip(seeds, cs):
            _check_draw(name, seed, x)
        x = np.array([d["estimate"] for d in cs], float)
        verdicts = [d["verdict"] for d in cs]
        counts = {k: verdicts.count(v) for k, v in (("holds_in", "holds"), ("unsettled_in", "not established"),
                                                    ("refuted_in", "refuted"))}
        found = {k: c.get(k) for k in counts} | {"draws": c["draws"], "verdicts": c["verdicts"]}
        if found != counts | {"draws": len(cs), "verdicts": verdicts} or not np.allclose(c["per_draw"], x):
            raise AssertionError(f"{name}: pooled per-draw numbers {found}, {c['per_draw']} are not the "
                                 f"draws' {counts}, {x.tolist()}")
        if len(x) > 1:
            sd = float(x.std(ddof=1))
            half = sps.t.ppf(0.975, len(x) - 1) * sd / math.sqrt(len(x))
            want = {"estimate": x.mean(), "lo": x.mean() - half, "hi": x.mean() + half, "between_sd": sd}
            bad = {k: (c[k], v) for k, v in want.items() if not _close(c[k], v)}
            if bad:
                raise AssertionError(f"{name}: pooled (found, recomputed) {bad}")
            t = c.get("threshold", 0.0)   # no spread: p is 1 at the threshold, else 0 (as stats does)
            p[name] = float(sps.ttest_1samp(x, t).pvalue) if sd > 0 else (1.0 if x.mean() == t else 0.0)
        _check_heterogeneity(name, c, cs, alpha)
    lists = {c["list"] for c in claims.values()}
    for f in lists:
        for name, hp in _holm({n: v for n, v in p.items() if claims[n]["list"] == f}).items():
            c = claims[name]
            t = c.get("threshold", 0.0)
            on_side = (c["estimate"] < t) == (c["side"] == "<0")
            want = ("not established" if hp >= alpha or c["estimate"] == t else
                    "holds" if on_side else "refuted")
            if not _close(c["holm_p"], hp) or c["verdict"] != want:
                raise AssertionError(f"{name}: Holm p {c['holm_p']} and verdict {c['verdict']!r}, "
                                     f"recomputed {hp} and {want!r}")


def _check_heterogeneity(name: str, c: dict, cs: list[dict], alpha: float) -> None:
    """I-squared and DerSimonian-Laird by their formulas (not statsmodels), from each draw's
    estimate and standard error (:func:`within_se`)."""
    pairs = [(d["estimate"], se ** 2) for d in cs if (se := within_se(d)) is not None]
    if c.get("se_draws") != len(pairs):
        raise AssertionError(f"{name}: {c.get('se_draws')} draws with a standard error, recomputed {len(pairs)}")
    if len(pairs) < 2:
        return
    x, v = np.array(pairs).T
    w = 1 / v
    q = float(np.sum(w * (x - np.sum(w * x) / w.sum()) ** 2))
    tau2 = max(0.0, (q - (len(x) - 1)) / (w.sum() - np.sum(w**2) / w.sum()))
    ws = 1 / (v + tau2)
    m, half = np.sum(ws * x) / ws.sum(), sps.norm.ppf(1 - alpha / 2) / math.sqrt(ws.sum())
    want = {"q": q, "i2": max(0.0, (q - len(x) + 1) / q) if q > 0 else 0.0, "tau2": tau2,
            "re_estimate": m, "re_lo": m - half, "re_hi": m + half}
    bad = {k: (c[k], val) for k, val in want.items() if not _close(c[k], val)}
    if bad:
        raise AssertionError(f"{name}: heterogeneity (found, recomputed) {bad}")


def check_pooled(pooled_: dict, summaries: Sequence[dict], alpha: float = stats.ALPHA) -> None:
    """:func:`pooled`'s block against the draws it pools (:func:`check_claims` on its
    claims, and its seeds, draw count and the trap's counts recomputed), and the other
    readings' pooled claims (:func:`pooled_readings`) where the summaries have them.
    Raises AssertionError naming what does not add up."""
    seeds = [s["seed"] for s in summaries]
    trap_ = {r: sum(bool(s["trap"][r]) for s in summaries) for r in READINGS}
    if pooled_["seeds"] != seeds or pooled_["draws"] != len(summaries) or pooled_["trap"] != trap_:
        raise AssertionError(f"pooled seeds {pooled_['seeds']}, draws {pooled_['draws']}, trap {pooled_['trap']}; "
                             f"the draws give {seeds}, {len(summaries)}, {trap_}")
    check_claims(pooled_["claims"], by_draw(summaries), seeds, alpha)
    over = pooled_readings(summaries, alpha)
    if over is not None:
        check_claims(over, by_draw(summaries, "readings"), seeds, alpha)
