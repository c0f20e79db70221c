"""The reproduction report: the paper's claims, our numbers, and a verdict per claim.

Final performance of a run is its mean over the last :func:`~planshape.experiments.stats.final_window`
episodes (1,000 for full-length runs). Over runs we report the mean and a 95 % Student-t
interval (clipped to [0, 6] for flags). A run "collects six flags" when its final mean flags
is >= 5.5. Learning speed is the mean return over the first :data:`EARLY_FRACTION` of a run's
episodes (an early window, not the whole run, whose area is dominated by the plateau).
Two final returns *tie at the optimum* when both means are within 30 (5 %) of the maximum
return 600 and their intervals overlap; a comparison that ties there is decided by learning
speed. Every statistic comes from :mod:`planshape.experiments.stats`.

Claims 1-12 are judged on the paper's experiments in the paper's settings (ω = 1, raw
terminal potential, ``mdp`` = the literal ``mdp-vi``); rows 13 onwards are beyond the paper.

Every verdict is computed from the numbers by the rule written next to it in
:data:`RULES` (and printed in the report); ``agrees`` / ``partly`` / ``disagrees``, or
``not run`` when an experiment the claim needs was not selected.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from planshape.envs.maze_map import MAX_RETURN
from planshape.experiments.reproduction.configs import (
    LEVEL_SWEEP,
    MAP_VARIANTS,
    PAPER_EXPERIMENTS,
    ExperimentConfig,
    default_configs,
    level_name,
)
from planshape.experiments.reproduction.runner import capped_episodes, load_run, resolve_level
from planshape.experiments.stats import final_mean, final_window, proportion_test, t_interval
from planshape.fileio import write_text_atomic

SIX = 5.5
AGREES, PARTLY, DISAGREES, NOT_RUN = "agrees", "partly", "disagrees", "not run"
#: Learning speed: mean return over this first fraction of a run's episodes.
EARLY_FRACTION = 0.1
#: Final returns within this of the maximum return 600 can tie "at the optimum".
OPT_TOLERANCE = 30.0
#: Significance level of the proportion test of claim 6a.
ALPHA = 0.05
#: Runs per experiment in the paper (claim 6a compares with its 10 of 10).
PAPER_RUNS = 10
#: Flags are in [0, 6]: intervals on them are clipped there.
FLAG_BOUNDS = (0.0, 6.0)


@cache
def wrong_sequence_steps() -> tuple[int, int]:
    """Low-level steps of the wrong-sequence plan's route, and of the merged hall's optimum.

    Computed by BFS over the world (:func:`planshape.envs.routes.pair_route_costs`), not typed in.
    """
    from planshape.envs.routes import pair_route_costs

    return pair_route_costs("wrong-sequence")


@dataclass
class Stat:
    """Final performance of one (config, shaping) over its runs."""

    returns: np.ndarray
    flags: np.ndarray
    steps: np.ndarray
    auc: float = 0.0
    visits: list[dict[str, int]] = field(default_factory=list)
    #: Mean return over the first EARLY_FRACTION of the episodes (mean over runs): learning speed.
    early: float = 0.0
    #: Episodes per run (of the runs loaded).
    episodes: int = 0
    #: Episodes cut at the step cap, per run (planshape's safeguard; the paper names no limit).
    capped: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    #: Knowledge revision, per run (revised shapings only): ``{"events": [...], "use": {...}}`` as
    #: the run file's ``revision_events`` / ``revision_use`` hold them (see the runner's ``_run_revised``).
    revisions: list[dict] = field(default_factory=list)

    @property
    def n(self) -> int:
        """Number of runs."""
        return int(self.returns.size)

    @property
    def ret(self) -> float:
        """Mean final return."""
        return float(self.returns.mean())

    @property
    def fl(self) -> float:
        """Mean final flags."""
        return float(self.flags.mean())

    @property
    def st(self) -> float:
        """Mean final steps per episode."""
        return float(self.steps.mean())

    @property
    def six(self) -> int:
        """Runs whose final mean flags is >= 5.5."""
        return int((self.flags >= SIX).sum())


Data = dict[tuple[str, str], Stat]


def collect(out: Path, configs: list[ExperimentConfig]) -> Data:
    """Load every run of the configs into :class:`Stat` objects (missing runs are skipped)."""
    data: Data = {}
    for c in configs:
        for s in c.shapings:
            rets, fls, sts, aucs, early, capped, visits, revisions = [], [], [], [], [], [], [], []
            episodes = 0
            for r in range(c.runs):
                a = load_run(out / "runs" / c.name / s / f"run{r}.npz")
                if a is None:
                    continue
                ret = a["env_return"]
                episodes = int(ret.size)
                rets.append(final_mean(ret))
                fls.append(final_mean(a["flags"]))
                sts.append(final_mean(a["steps"]))
                aucs.append(ret.mean())
                early.append(ret[: early_window(ret.size)].mean())
                capped.append(capped_episodes(a, c.max_episode_steps))
                if "entries" in a:
                    visits.append(
                        {"abstract": int(a["visited_abstract"].sum()), "states": int(a["visited_states"].sum())}
                    )
                if "revision_events" in a:
                    revisions.append({"events": [json.loads(str(e)) for e in a["revision_events"]],
                                      "use": json.loads(str(a["revision_use"]))})
            if rets:
                data[(c.name, s)] = Stat(
                    np.array(rets), np.array(fls), np.array(sts), float(np.mean(aucs)), visits,
                    float(np.mean(early)), episodes, np.array(capped, dtype=np.int64), revisions,
                )
    return data


def early_window(episodes: int) -> int:
    """The first episodes whose mean return measures learning speed (10 %, at least 1)."""
    return max(1, int(episodes * EARLY_FRACTION))


@dataclass
class Verdict:
    """One claim's outcome."""

    number: int
    claim: str
    paper: str
    measured: str
    verdict: str
    rule: str
    explanation: str = ""


def _fmt(s: Stat, what: str = "ret") -> str:
    arr = {"ret": s.returns, "flags": s.flags, "steps": s.steps}[what]
    lo, hi = t_interval(arr, bounds=FLAG_BOUNDS if what == "flags" else None)
    digits = 2 if what == "flags" else 1
    return f"{arr.mean():.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    (alo, ahi), (blo, bhi) = t_interval(a), t_interval(b)
    return alo <= bhi and blo <= ahi


def tie_at_optimum(a: Stat, b: Stat) -> bool:
    """Both final returns are within 30 of the optimum 600 and their 95 % intervals overlap."""
    top = MAX_RETURN - OPT_TOLERANCE
    return a.ret >= top and b.ret >= top and _overlap(a.returns, b.returns)


def worse(a: Stat, b: Stat) -> tuple[bool, str]:
    """Whether ``a`` does worse than ``b``, and how it was decided.

    By mean final return, unless the two tie at the optimum (:func:`tie_at_optimum`); then by
    learning speed (mean return over the first 10 % of the episodes).
    """
    if tie_at_optimum(a, b):
        return a.early < b.early, f"tie at 600, learning speed {a.early:.1f} vs {b.early:.1f}"
    return a.ret < b.ret, f"final return {a.ret:.1f} vs {b.ret:.1f}"


def _desc(s: Stat) -> str:
    return f"return {_fmt(s)}, flags {s.fl:.2f}, steps {s.st:.0f}, 6-flag runs {s.six}/{s.n}"


def _flags(s: Stat) -> str:
    return f"flags {_fmt(s, 'flags')}, 6-flag runs {s.six}/{s.n}"


def _grade(passed: int, total: int) -> str:
    if passed == total:
        return AGREES
    return PARTLY if passed > 0 else DISAGREES


def _judged(v: Verdict, checks: list[bool], measured: str) -> Verdict:
    """``v`` graded by its checks (all: agrees, some: partly, none: disagrees); unchanged (not run) without any."""
    if not checks:
        return v
    v.measured = measured
    v.verdict = _grade(sum(checks), len(checks))
    if v.verdict != AGREES:
        v.explanation = f"{sum(checks)} of {len(checks)} checks hold."
    return v


def _need(d: Data, *keys: tuple[str, str]) -> bool:
    return all(k in d for k in keys)


Rule = Callable[[Data], Verdict]


def _c1(d: Data) -> Verdict:
    rule = "agrees if every run's final flags is in [0.5, 1.5]; partly if at least half are; else disagrees"
    v = Verdict(
        1,
        "SARSA, no shaping: every run converges to bringing only flag D to the goal",
        "all 10 runs collect one flag (D)",
        "",
        NOT_RUN,
        rule,
    )
    if not _need(d, ("fig3", "none")):
        return v
    s = d[("fig3", "none")]
    ok = int(((s.flags >= 0.5) & (s.flags <= 1.5)).sum())
    v.measured = f"{_desc(s)}; {ok}/{s.n} runs at ~1 flag"
    v.verdict = AGREES if ok == s.n else (PARTLY if 2 * ok >= s.n else DISAGREES)
    if v.verdict != AGREES:
        v.explanation = f"{s.n - ok} of {s.n} runs end with a mean of {s.fl:.2f} flags rather than 1."
    return v


def _c2(d: Data) -> Verdict:
    rule = (
        "three checks: (a) plan and composed each have >= 1 six-flag run; (b) none, mdp and flags have none; "
        "(c) the paper's \"(though not in all runs)\": plan and composed together have at least one run "
        "without six flags. agrees if all hold; partly if at least one of plan/composed has a six-flag run and "
        "more of them than every other shaping; else disagrees"
    )
    v = Verdict(
        2,
        "SARSA: only plan and composed shaping learn to collect all six flags (not in every run)",
        "plan and composed reach 6 flags in some runs; the others never",
        "",
        NOT_RUN,
        rule,
    )
    keys = [("fig3", s) for s in ("none", "plan", "mdp", "flags", "composed")]
    if not _need(d, *keys):
        return v
    six = {k[1]: d[k].six for k in keys}
    v.measured = ", ".join(f"{k} {n}/{d[('fig3', k)].n}" for k, n in six.items()) + " six-flag runs"
    others = max(six["none"], six["mdp"], six["flags"])
    informed_runs = d[("fig3", "plan")].n + d[("fig3", "composed")].n
    not_all = six["plan"] + six["composed"] < informed_runs
    if six["plan"] > 0 and six["composed"] > 0 and others == 0 and not_all:
        v.verdict = AGREES
    elif max(six["plan"], six["composed"]) > others:
        v.verdict = PARTLY
    else:
        v.verdict = DISAGREES
    if v.verdict != AGREES:
        v.explanation = (
            f"plan {six['plan']}, composed {six['composed']} six-flag runs; the best other shaping has {others}"
            + ("; plan and composed reach six flags in every run, the paper says not in all." if not not_all
               else ".")
        )
    return v


def _c3(d: Data) -> Verdict:
    rule = (
        "mdp does worse than X when its mean final return is below X's, or, when the two tie at the optimum "
        "(both within 30 of 600, 95 % intervals overlapping), when its learning speed (mean return over the "
        "first 10 % of the episodes) is below X's. agrees if mdp does worse than both plan and flags; partly if "
        "than one; else disagrees"
    )
    v = Verdict(
        3,
        "SARSA: mdp shaping does worse than plan shaping and also worse than flags shaping",
        "mdp is particularly worse than plan and than the less informed flags",
        "",
        NOT_RUN,
        rule,
    )
    if not _need(d, ("fig3", "mdp"), ("fig3", "plan"), ("fig3", "flags")):
        return v
    m, p, f = (d[("fig3", s)] for s in ("mdp", "plan", "flags"))
    (wp, hp), (wf, hf) = worse(m, p), worse(m, f)
    v.measured = (
        f"final return mdp {_fmt(m)}, plan {_fmt(p)}, flags {_fmt(f)}; mdp vs plan: {hp}; mdp vs flags: {hf}"
    )
    v.verdict = _grade(int(wp) + int(wf), 2)
    if v.verdict != AGREES:
        v.explanation = "mdp does not do worse than " + " and ".join(
            f"{n} ({h})" for n, w, h in (("plan", wp, hp), ("flags", wf, hf)) if not w
        ) + "."
    return v


def _c4(d: Data) -> Verdict:
    rule = (
        "ratio = distinct abstract states entered by mdp / by plan in the first 50 episodes (mean over runs); "
        "agrees if 1.5 <= ratio <= 2.5; partly if ratio > 1.1; else disagrees"
    )
    v = Verdict(
        4,
        "Fig. 4: mdp shaping enters about twice as many distinct abstract states as plan shaping "
        "in the first 50 episodes",
        "202 vs 106 abstract states (6876 vs 3141 low-level), one run",
        "",
        NOT_RUN,
        rule,
    )
    if (
        not _need(d, ("fig3", "mdp"), ("fig3", "plan"))
        or not d[("fig3", "mdp")].visits
        or not d[("fig3", "plan")].visits
    ):
        return v
    m, p = d[("fig3", "mdp")].visits, d[("fig3", "plan")].visits
    ma, pa = np.mean([x["abstract"] for x in m]), np.mean([x["abstract"] for x in p])
    ms, ps = np.mean([x["states"] for x in m]), np.mean([x["states"] for x in p])
    ratio = ma / max(pa, 1e-9)

    def rng(xs: list[dict[str, int]], k: str) -> str:
        vals = [x[k] for x in xs]
        return f"{min(vals)}-{max(vals)}"

    v.measured = (
        f"run 0: {m[0]['abstract']} vs {p[0]['abstract']} abstract ({m[0]['states']} vs "
        f"{p[0]['states']} low-level); mean over {len(m)} runs {ma:.0f} vs {pa:.0f} "
        f"({ms:.0f} vs {ps:.0f}); range over runs mdp {rng(m, 'abstract')}, plan {rng(p, 'abstract')} abstract "
        f"(the paper's numbers are from one run); ratio of the means {ratio:.2f}"
    )
    v.verdict = AGREES if 1.5 <= ratio <= 2.5 else (PARTLY if ratio > 1.1 else DISAGREES)
    if v.verdict != AGREES:
        v.explanation = f"mdp enters {ratio:.2f} times as many abstract states as plan, not about 2."
    return v


def _c5(d: Data) -> Verdict:
    rule = (
        "agrees if 5.4 lies in the 95 % interval of the mean final flags (clipped to [0, 6]); partly if "
        "|mean - 5.4| <= 0.8; else disagrees. Not an independent test: Dyna-Q's planning steps n were "
        "calibrated on this claim (docs/reproduction.md)"
    )
    v = Verdict(5, "Dyna-Q, no shaping: 5.4 flags on average", "5.4 flags on average over 10 runs", "", NOT_RUN, rule)
    if not _need(d, ("fig7", "none")):
        return v
    s = d[("fig7", "none")]
    lo, hi = t_interval(s.flags, bounds=FLAG_BOUNDS)
    v.measured = f"flags {_fmt(s, 'flags')}; {_desc(s)}"
    gap = abs(s.fl - 5.4)
    v.verdict = AGREES if lo <= 5.4 <= hi else (PARTLY if gap <= 0.8 else DISAGREES)
    if v.verdict != AGREES:
        v.explanation = f"5.4 is outside the interval [{lo:.2f}, {hi:.2f}] of the mean final flags {s.fl:.2f}."
    return v


def _c6(d: Data) -> Verdict:
    rule = (
        "two parts: (a) the six-flag runs of plan and of composed are each consistent with the paper's 10 of 10: "
        "Fisher's exact test of k/n against 10/10 does not reject at the 5 % level (10 runs cannot tell 8/10 "
        "from 10/10); (b) learning speed, the mean return over the first 10 % of the episodes (an early window, "
        "not the plateau), of each of composed, mdp and plan exceeds that of none and flags. agrees if both "
        "hold; partly if one; else disagrees"
    )
    v = Verdict(
        6,
        "Dyna-Q: plan and composed collect all six flags in all runs; composed, mdp and plan learn fastest",
        "6 flags in all 10 runs (plan, composed); informed shapings fastest almost all the time",
        "",
        NOT_RUN,
        rule,
    )
    names = ("none", "plan", "mdp", "flags", "composed")
    if not _need(d, *[("fig7", s) for s in names]):
        return v
    s = {n: d[("fig7", n)] for n in names}
    pv = {n: proportion_test(s[n].six, s[n].n, PAPER_RUNS, PAPER_RUNS) for n in ("plan", "composed")}
    a = all(p >= ALPHA for p in pv.values())
    b = min(s[n].early for n in ("composed", "mdp", "plan")) > max(s["none"].early, s["flags"].early)
    v.measured = (
        f"six-flag runs plan {s['plan'].six}/{s['plan'].n} (Fisher p = {pv['plan']:.3f} against 10/10), composed "
        f"{s['composed'].six}/{s['composed'].n} (p = {pv['composed']:.3f}); mean return over the first 10 % of "
        "the episodes " + ", ".join(f"{n} {s[n].early:.1f}" for n in names)
    )
    v.verdict = _grade(int(a) + int(b), 2)
    if v.verdict != AGREES:
        v.explanation = ((
            "fewer six-flag runs than the paper's 10/10, significantly (p < 0.05). " if not a else ""
        ) + ("an uninformed shaping learns as fast as an informed one in the early window." if not b else "")).strip()
    return v


def _c7(d: Data) -> Verdict:
    rule = (
        "the paper says only that there are \"no problems\" and that the E-B transition is well rewarded once "
        "discovered: for each learner with plan shaping, the plan-too-long world's final return is at least the "
        "correct world's minus 30 (5 % of 600). agrees if it holds for every learner; partly if for one; else "
        "disagrees. Shortcut use (final steps against the correct world's) is reported as information"
    )
    v = Verdict(
        7,
        "Plan too long: no harm; the agent finds and uses the shortcut roomE-roomB",
        "no problems for the agent; the E-B transition is well rewarded",
        "",
        NOT_RUN,
        rule,
    )
    pairs = [
        (
            lr,
            ("plan-too-long-sarsa" if lr == "sarsa" else "plan-too-long-dyna", "plan"),
            ("fig3" if lr == "sarsa" else "fig7", "plan"),
        )
        for lr in ("sarsa", "dyna")
    ]
    pairs = [p for p in pairs if _need(d, p[1], p[2])]
    if not pairs:
        return v
    checks, parts, expl = 0, [], []
    for lr, k, ref in pairs:
        a, b = d[k], d[ref]
        ret_ok = a.ret >= b.ret - 30
        checks += int(ret_ok)
        shortcut = "uses the shortcut" if a.st < b.st else "does not use the shortcut"
        parts.append(
            f"{lr}: return {a.ret:.1f} vs correct {b.ret:.1f}; information: final steps {a.st:.1f} vs correct "
            f"{b.st:.1f} ({shortcut})"
        )
        if not ret_ok:
            expl.append(f"{lr}'s return {a.ret:.1f} is more than 30 below {b.ret:.1f}")
    v.measured = "; ".join(parts)
    v.verdict = _grade(checks, len(pairs))
    v.explanation = "; ".join(expl) + ("." if expl else "")
    return v


def _c8(d: Data) -> Verdict:
    rule = (
        "three checks: (a) SARSA plan's final return is at least 100 below SARSA plan in the correct world; "
        "(b) Dyna-Q plan's final flags >= 5.5 (close to optimum); (c) Dyna-Q plan does better than none and "
        "than flags: a higher mean final return or, where the two tie at the optimum (both within 30 of 600, "
        "intervals overlapping), a higher learning speed (mean return over the first 10 % of the episodes). "
        "agrees if all hold; partly if some; else disagrees"
    )
    v = Verdict(
        8,
        "Impossible transition: destructive for SARSA; Dyna-Q near optimum, plan better than none and flags",
        "SARSA fails; Dyna-Q close to optimum with plan > none, flags",
        "",
        NOT_RUN,
        rule,
    )
    keys = [
        ("impossible-transition-sarsa", "plan"),
        ("fig3", "plan"),
        ("impossible-transition-dyna", "plan"),
        ("impossible-transition-dyna", "none"),
        ("impossible-transition-dyna", "flags"),
    ]
    if not _need(d, *keys):
        return v
    sp, cp, dp, dn, df = (d[k] for k in keys)
    (wn, hn), (wf, hf) = worse(dn, dp), worse(df, dp)
    a, b, c = sp.ret <= cp.ret - 100, dp.fl >= SIX, wn and wf
    v.measured = (
        f"SARSA plan {sp.ret:.1f} vs correct {cp.ret:.1f}; Dyna-Q plan {_desc(dp)}; Dyna-Q none "
        f"{dn.ret:.1f} ({hn}), flags {df.ret:.1f} ({hf})"
    )
    v.verdict = _grade(int(a) + int(b) + int(c), 3)
    expl = []
    if not a:
        expl.append(f"SARSA plan keeps {sp.ret:.1f} of the correct world's {cp.ret:.1f}")
    if not b:
        expl.append(f"Dyna-Q plan ends with {dp.fl:.2f} flags")
    if not c:
        expl.append(f"Dyna-Q plan does not beat none ({hn}) and flags ({hf})")
    v.explanation = "; ".join(expl) + ("." if expl else "")
    return v


def _better_than(
    d: Data,
    configs: tuple[str, ...],
    test: Callable[[Stat], bool],
    target: tuple[str, str],
    number: int,
    claim: str,
    paper: str,
    rule: str,
    what: str,
) -> Verdict:
    v = Verdict(number, claim, paper, "", NOT_RUN, rule)
    if target not in d:
        return v
    winners = [k for k in d if k[0] in configs and test(d[k])]
    hit = target in winners
    others = [f"{c}/{s}" for c, s in winners if (c, s) != target]
    t = d[target]
    v.measured = f"{target[0]}/{target[1]}: {_desc(t)}; others {what}: {', '.join(others) or 'none'}"
    v.verdict = AGREES if hit and not others else (PARTLY if hit else DISAGREES)
    if not hit:
        v.explanation = f"{target[0]}/{target[1]} does not do better than the plan ({_desc(t)})."
    elif others:
        v.explanation = f"also better than the plan: {', '.join(others)}."
    return v


def _c9(d: Data) -> Verdict:
    rule = (
        "a (config, shaping) does better than the given plan when its mean final flags > 5.25 (the plan "
        "collects 5). agrees if only Dyna-Q/plan does; partly if it does and others too; else disagrees"
    )
    return _better_than(
        d,
        ("missing-goal-sarsa", "missing-goal-dyna"),
        lambda s: s.fl > 5.25,
        ("missing-goal-dyna", "plan"),
        9,
        "Missing goal: only Dyna-Q with plan shaping does better than the given plan",
        "only Dyna-Q + STRIPS-based shaping beats the 5-flag plan",
        rule,
        "with > 5.25 flags",
    )


def _c10(d: Data) -> Verdict:
    rule = (
        f"a (config, shaping) does better than the sub-optimal plan when its mean final flags >= 5.5 and mean "
        f"final steps < {wrong_sequence_steps()[0]} (the plan's route; optimum {wrong_sequence_steps()[1]}; "
        "final steps include the 1 % exploration). agrees if only Dyna-Q/composed does; partly if it does and "
        "others too; else disagrees"
    )
    return _better_than(
        d,
        ("wrong-sequence-sarsa", "wrong-sequence-dyna"),
        lambda s: s.fl >= SIX and s.st < wrong_sequence_steps()[0],
        ("wrong-sequence-dyna", "composed"),
        10,
        "Wrong sequence: only Dyna-Q with composed shaping does better than the sub-optimal plan",
        "only Dyna-Q + composed beats the B, A, C, E, F, D plan",
        rule,
        f"with 6 flags in < {wrong_sequence_steps()[0]} steps",
    )


def _c11(d: Data) -> Verdict:
    rule = (
        "for each of the paper's experiments (fig3, fig7 and the four wrong-knowledge worlds with both learners; "
        "not the variants beyond the paper), plan or composed has the best mean final return, or ties with the "
        "best at the optimum (both within 30 of 600, intervals overlapping); equal returns count for "
        "plan-based, and the shaping shown is the one the rule credits. agrees if in every experiment; partly "
        "if in at least half; else disagrees"
    )
    v = Verdict(
        11,
        "Overall: with plan-based shaping the learners do best, even when the plan is wrong",
        "RL performs best with STRIPS-based shaping even with wrong plans",
        "",
        NOT_RUN,
        rule,
    )
    configs = [c for c in PAPER_EXPERIMENTS if (c, "plan") in d and (c, "none") in d]
    if not configs:
        return v
    good, parts = 0, []
    for c in configs:
        stats = {s: st for (cc, s), st in d.items() if cc == c}
        best_name = max(stats, key=lambda s: stats[s].ret)
        best = stats[best_name]
        credited = best_name if best_name in ("plan", "composed") else None
        for name in () if credited else ("plan", "composed"):
            st = stats.get(name)
            if st is not None and (st.ret >= best.ret or tie_at_optimum(st, best)):
                credited = name
                break
        ok = credited is not None
        good += int(ok)
        if ok and credited != best_name:
            parts.append(f"{c}: {credited} ({stats[credited].ret:.1f}, ties with {best_name} {best.ret:.1f})")
        else:
            parts.append(f"{c}: {best_name} ({best.ret:.1f})")
    v.measured = "best shaping: " + "; ".join(parts)
    v.verdict = AGREES if good == len(configs) else (PARTLY if 2 * good >= len(configs) else DISAGREES)
    if v.verdict != AGREES:
        v.explanation = f"plan-based shaping is best in {good} of {len(configs)} experiments."
    return v


def _c12(d: Data) -> Verdict:
    rule = (
        "SARSA on the correct world: (a) mdp-path's mean final return >= plan's minus 30 (5 % of 600); "
        "(b) mdp-path's mean final return exceeds mdp's. agrees if both; partly if one; else disagrees"
    )
    v = Verdict(
        12,
        "The proposed improvement: mdp-path shaping with SARSA does as well as plan shaping, where mdp fails",
        "proposed in VII-A1, not evaluated in the paper",
        "",
        NOT_RUN,
        rule,
    )
    if not _need(d, ("mdp-path-sarsa", "mdp-path"), ("fig3", "plan"), ("fig3", "mdp")):
        return v
    x, p, m = d[("mdp-path-sarsa", "mdp-path")], d[("fig3", "plan")], d[("fig3", "mdp")]
    a, b = x.ret >= p.ret - 30, x.ret > m.ret
    v.measured = f"mdp-path {_fmt(x)}, plan {_fmt(p)}, mdp {_fmt(m)}"
    v.verdict = _grade(int(a) + int(b), 2)
    if v.verdict != AGREES:
        v.explanation = f"mdp-path ({x.ret:.1f}) vs plan ({p.ret:.1f}) and mdp ({m.ret:.1f})."
    return v


#: The claims' rules, in order (the numbering of the report).
RULES: list[Rule] = [_c1, _c2, _c3, _c4, _c5, _c6, _c7, _c8, _c9, _c10, _c11, _c12]


def _c13(d: Data) -> Verdict:
    rule = (
        "beyond the paper, so the verdict is about our expectation: on the wrong-sequence world, Fig. 1 over the "
        "cost-aware plan collects six flags in shorter routes than the given B, A, C, E, F, D plan "
        f"(mean final steps < plan shaping's and < {wrong_sequence_steps()[0]}), for each learner; on the correct "
        "world it does as well as the Fig. 5 plan (return within 30). agrees if all hold; partly if some; "
        "else disagrees"
    )
    v = Verdict(
        13,
        "Beyond the paper: a plan that knows the low-level cost repairs the wrong sequence",
        "not in the paper (Sections VII-B4 and VIII name the cause: STRIPS plans ignore low-level costs)",
        "",
        NOT_RUN,
        rule,
    )
    checks, parts = [], []
    for learner, given, fig in (("sarsa", "wrong-sequence-sarsa", "fig3"), ("dyna", "wrong-sequence-dyna", "fig7")):
        ws, base = (f"wrong-sequence-cost-aware-{learner}", "cost-aware"), (given, "plan")
        if _need(d, ws, base):
            x, b = d[ws], d[base]
            checks.append(x.fl >= SIX and x.st < b.st and x.st < wrong_sequence_steps()[0])
            parts.append(f"wrong sequence {learner}: cost-aware {_desc(x)}; given plan {_desc(b)}")
        ca, f5 = (f"cost-aware-{learner}", "cost-aware"), (fig, "plan")
        if _need(d, ca, f5):
            x, b = d[ca], d[f5]
            checks.append(x.ret >= b.ret - 30)
            parts.append(f"correct {learner}: cost-aware {_desc(x)}; Fig. 5 plan {_desc(b)}")
    return _judged(v, checks, "; ".join(parts))


def _recheck(number: int, title: str, paper: str, rule: str, claims: list[Rule],
             view: Callable[[Data], Data | None]) -> Rule:
    """A row that re-evaluates some claims, by their own rules, on a view of the data."""

    def rule_fn(d: Data) -> Verdict:
        v = Verdict(number, title, paper, "", NOT_RUN,
                    rule + ". agrees if all re-checked claims agree; disagrees if all disagree; else partly")
        data = view(d)
        if not data:
            return v
        sub = [c(data) for c in claims]
        if any(x.verdict == NOT_RUN for x in sub):
            return v
        v.measured = "; ".join(f"claim {x.number}: {x.verdict} ({x.measured})" for x in sub)
        v.verdict = _combine([x.verdict for x in sub])
        if v.verdict != AGREES:
            v.explanation = " ".join(f"Claim {x.number}: {x.explanation}" for x in sub if x.explanation)
        return v

    return rule_fn


def _combine(verdicts: list[str]) -> str:
    """One verdict for claims re-checked together: a claim that partly holds is not a failure."""
    if all(x == AGREES for x in verdicts):
        return AGREES
    if all(x == DISAGREES for x in verdicts):
        return DISAGREES
    return PARTLY


def _as_headline(config: str, headline: str = "fig3", borrow: tuple[str, ...] = ()) -> Callable[[Data], Data | None]:
    """The runs of a variant config, seen as if they were ``headline``'s.

    Shapings in ``borrow`` that the variant did not run are taken from the headline config
    (only for shapings the variant's settings cannot change, i.e. ``none`` without a potential).
    """

    def view(d: Data) -> Data | None:
        out = {(headline, s): st for (c, s), st in d.items() if c == config}
        if not out:
            return None
        for s in borrow:
            if (headline, s) not in out and (headline, s) in d:
                out[(headline, s)] = d[(headline, s)]
        return out

    return view


def _swap(headline: str, config: str, shaping: str, as_shaping: str = "mdp") -> Callable[[Data], Data | None]:
    """The headline's runs with ``as_shaping`` replaced by ``config``'s ``shaping``."""

    def view(d: Data) -> Data | None:
        if (config, shaping) not in d:
            return None
        out = {k: st for k, st in d.items() if k[0] == headline}
        out[(headline, as_shaping)] = d[(config, shaping)]
        return out

    return view


def _both_views(*views: Callable[[Data], Data | None]) -> Callable[[Data], Data | None]:
    def view(d: Data) -> Data | None:
        parts = [v(d) for v in views]
        if any(p is None for p in parts):
            return None
        out: Data = {}
        for p in parts:
            out.update(p or {})
        return out

    return view


_c14 = _recheck(
    14,
    "Variant: claims 1-3 with Phi(terminal) = 0, planshape's default (SARSA)",
    "the paper does not zero the potential of terminal states (the headline keeps it)",
    "claims 1-3 re-evaluated on SARSA runs with the terminal potential zeroed (config fig3-zero-terminal, "
    "omega = 1; its none runs are fig3's, which have no potential to zero)",
    [_c1, _c2, _c3],
    _as_headline("fig3-zero-terminal", borrow=("none",)),
)
_c15 = _recheck(
    15,
    "Variant: claims 1-3 with potentials scaled to the return 600, planshape's default (SARSA)",
    "Fig. 5 gives potentials in plan steps, omega = 1 (the headline)",
    "claims 1-3 re-evaluated on SARSA runs with scale \"auto\" (config fig3-scaled: each potential's maximum "
    "is the maximum return 600; raw terminal potential; its none runs are fig3's, which have no potential to "
    "scale)",
    [_c1, _c2, _c3],
    _as_headline("fig3-scaled", borrow=("none",)),
)
_c16 = _recheck(
    16,
    "Claims 2-4 with an abstract MDP that pays per flag on arrival in roomD (SARSA)",
    "the paper's abstract MDP rewards entering the abstract goal state; its exact form is not given",
    "claims 2-4 re-evaluated with the mdp shaping replaced by the abstract MDP of the maze's own reward "
    "(config fig3-mdp-return: the episode may end in roomD, 100 per flag, gamma 0.99; the other shapings from "
    "fig3); this tests an explanation of claims 2-4, not a claim of the paper",
    [_c2, _c3, _c4],
    _swap("fig3", "fig3-mdp-return", "mdp-return"),
)
_c17 = _recheck(
    17,
    "Variant: claim 6 with potentials scaled to the return 600 (Dyna-Q)",
    "Fig. 5 gives potentials in plan steps, omega = 1 (the headline)",
    "claim 6 re-evaluated on Dyna-Q runs with scale \"auto\" (config fig7-scaled; its none runs are fig7's). "
    "Claim 5 is about no shaping, which the scale does not change, so it is not re-checked",
    [_c6],
    _as_headline("fig7-scaled", "fig7", borrow=("none",)),
)
_c18 = _recheck(
    18,
    "Variant: claims 2-4 and 6 with the shifted-distance MDP potential (the reproduction's mdp before issue 10)",
    "the paper uses the abstract MDP's value function directly (Section III-B), not shifted to 0 at z0",
    "claims 2-4 (SARSA, config fig3-mdp-shifted) and 6 (Dyna-Q, config fig7-mdp-shifted) re-evaluated with the "
    "mdp shaping replaced by omega * (d(z0) - d(z)), Phi(z0) = 0; the other shapings from fig3 and fig7",
    [_c2, _c3, _c4, _c6],
    _both_views(_swap("fig3", "fig3-mdp-shifted", "mdp-shifted"), _swap("fig7", "fig7-mdp-shifted", "mdp-shifted")),
)


def _sweep(d: Data, shaping: str) -> list[tuple[float, Stat]]:
    keys = [(c, (f"level-{level_name(c)}", shaping)) for c in LEVEL_SWEEP]
    return [(c, d[k]) for c, k in keys if k in d]


def _c19(d: Data) -> Verdict:
    rule = (
        "our explanation, beyond the paper. Let plan and mdp be fig3's plan and mdp-vi runs and m the midpoint "
        "of their mean final flags (computed from the data). Precondition: mdp-vi fails, its mean final flags "
        "at least 1 below plan's. Checks: (a) plan + Phi_mdp-vi(z0) (level-control) fails like mdp-vi: its mean "
        "final flags is below m; (b) mdp-vi - Phi_mdp-vi(z0) (level-relative) does not: its mean final flags is "
        "above m. agrees if the precondition and both checks hold; partly if the precondition and one check; "
        "else disagrees. The sweep of the constant c (plan and mdp-shifted, 5 runs each) and Q initialised to "
        "-Phi_mdp-vi(z0) are reported as information"
    )
    v = Verdict(
        19,
        "Beyond the paper: the MDP failure is a level effect (Phi's level at the start, with Q initialised to 0)",
        "not in the paper: Section VII-A1 explains the failure by the many paths the MDP rewards",
        "",
        NOT_RUN,
        rule,
    )
    keys = [("fig3", "plan"), ("fig3", "mdp"), ("level-control", "plan"), ("level-relative", "mdp-relative")]
    if not _need(d, *keys):
        return v
    p, m, ctl, rel = (d[k] for k in keys)
    mid = (p.fl + m.fl) / 2
    pre, a, b = p.fl - m.fl >= 1.0, ctl.fl < mid, rel.fl > mid
    parts = [
        f"fig3 plan {_flags(p)}; fig3 mdp-vi {_flags(m)}; midpoint {mid:.2f}",
        f"plan + level {_flags(ctl)}",
        f"mdp-vi - level {_flags(rel)}",
    ]
    for shaping in ("plan", "mdp-shifted"):
        sw = _sweep(d, shaping)
        if sw:
            parts.append(f"sweep {shaping}: " + ", ".join(f"c={c:g} {st.fl:.2f}" for c, st in sw))
    if ("fig3-q-init-minus-level", "mdp") in d:
        parts.append(f"mdp-vi with Q0 = -level {_flags(d[('fig3-q-init-minus-level', 'mdp')])}")
    v.measured = "; ".join(parts)
    v.verdict = _grade(int(a) + int(b), 2) if pre else DISAGREES
    if not pre:
        v.explanation = f"mdp-vi does not fail here ({m.fl:.2f} flags against plan's {p.fl:.2f}): nothing to explain."
    elif v.verdict != AGREES:
        v.explanation = " ".join(
            x
            for x, ok in (
                (f"plan + level keeps {ctl.fl:.2f} flags (above the midpoint {mid:.2f}).", a),
                (f"mdp-vi - level ends at {rel.fl:.2f} flags (not above the midpoint {mid:.2f}).", b),
            )
            if not ok
        )
    return v


_c20 = _recheck(
    20,
    "Sensitivity: claims 1-3 with Q initialised to Phi_mdp-vi(z0) instead of 0 (SARSA)",
    "the paper does not give Q's initial value; 0 is the usual reading",
    "claims 1-3 re-evaluated on SARSA runs with every Q entry starting at Phi_mdp-vi(z0) (config "
    "fig3-q-init-level); by Wiewiora (2003) this is like adding that constant to every potential, so the level "
    "explanation (row 19) predicts that plan shaping fails here",
    [_c1, _c2, _c3],
    _as_headline("fig3-q-init-level"),
)
def _c21(d: Data) -> Verdict:
    rule = (
        "SARSA runs whose greedy ties go to the lowest action index (config fig3-tie-first; shapings plan, mdp, "
        "flags, composed). No shaping is not run: it never leaves its first greedy loop (every --quick episode "
        "ran to the 10,000-step cap), so claim 1 is not re-checked. Checks: claim 2 without none (plan and "
        "composed each have a six-flag run, mdp and flags none) and claim 3 by its own rule. agrees if both "
        "hold; partly if one; else disagrees"
    )
    v = Verdict(
        21,
        "Sensitivity: claims 2-3 with greedy ties broken by the first action (SARSA)",
        "the paper does not say how greedy ties are broken; planshape breaks them uniformly at random",
        "",
        NOT_RUN,
        rule,
    )
    view = _as_headline("fig3-tie-first")(d)
    if not view or not _need(view, *[("fig3", s) for s in ("plan", "mdp", "flags", "composed")]):
        return v
    six = {s: view[("fig3", s)].six for s in ("plan", "mdp", "flags", "composed")}
    c2 = six["plan"] > 0 and six["composed"] > 0 and six["mdp"] == 0 and six["flags"] == 0
    c3 = _c3(view)
    v.measured = (
        ", ".join(f"{s} {n}/{view[('fig3', s)].n}" for s, n in six.items())
        + f" six-flag runs; claim 3: {c3.verdict} ({c3.measured})"
    )
    v.verdict = _grade(int(c2) + int(c3.verdict == AGREES), 2)
    if v.verdict != AGREES:
        v.explanation = (("claim 2 without none does not hold. " if not c2 else "") + (
            f"Claim 3: {c3.explanation}" if c3.verdict != AGREES else ""
        )).strip()
    return v


def _c22(d: Data) -> Verdict:
    rule = (
        "claims 1-4 re-evaluated, by their own rules, on SARSA runs on each other reconstruction of Fig. 2's map "
        f"(configs {', '.join(f'fig3-{m}' for m in MAP_VARIANTS)}; pairs correct-<name>: other door placements, "
        "the same knowledge and Fig. 5 plan). agrees if every re-checked claim agrees on every map; partly if at "
        "least one does; else disagrees"
    )
    v = Verdict(
        22,
        "The map is a reconstruction: claims 1-4 on other maps consistent with the paper (SARSA)",
        "Fig. 2 is only described in the paper",
        "",
        NOT_RUN,
        rule,
    )
    subs, parts = [], []
    for m in MAP_VARIANTS:
        view = _as_headline(f"fig3-{m}")(d)
        if not view:
            continue
        sub = [c(view) for c in (_c1, _c2, _c3, _c4)]
        if all(x.verdict == NOT_RUN for x in sub):
            continue
        # A claim that could not be judged on a map counts as not agreeing (and says so).
        subs += sub
        ratio = sub[3].measured.rsplit("ratio of the means ", 1)[-1] if sub[3].verdict != NOT_RUN else "not run"
        parts.append(f"{m}: " + ", ".join(f"claim {x.number} {x.verdict}" for x in sub) + f" (claim-4 ratio {ratio})")
    if not subs:
        return v
    v.measured = "; ".join(parts)
    v.verdict = _grade(sum(x.verdict == AGREES for x in subs), len(subs))
    if v.verdict != AGREES:
        v.explanation = f"{sum(x.verdict == AGREES for x in subs)} of {len(subs)} re-checked claims agree."
    return v


# ----------------------------------------------------------------------------- knowledge revision


@cache
def expected_revision(pair: str) -> tuple[frozenset[str], frozenset[str], frozenset[str]]:
    """What revision should find on a pair: ``(doors to add, doors to remove, goal atoms to add)``.

    Computed from the data, not typed in: the world's doors are the ``next-to`` facts of the map's
    area adjacency (:meth:`~planshape.envs.maze_map.FlagMap.area_adjacency`), the knowledge's are the
    ``next-to`` facts of the pair's problem; the goal should ask for every flag of the map.
    """
    from planshape.envs import get_pair, load_map
    from planshape.experiments.reproduction.runner import _task

    p = get_pair(pair)
    fmap = load_map(p.map_name)
    task = _task(p.domain, p.problem)
    world = {f"next-to({a.lower()},{b.lower()})" for a, b in fmap.area_adjacency()}
    known = {a for a in task.init if a.startswith("next-to(")}
    goals = {f"taken({f.lower()})" for f in fmap.flag_names} - set(task.goal)
    return frozenset(world - known), frozenset(known - world), frozenset(goals)


def _changes(run: dict) -> tuple[frozenset[str], frozenset[str], frozenset[str]]:
    """The net ``(added, removed, goals added)`` of a run's applied revisions."""
    added: set[str] = set()
    removed: set[str] = set()
    goals: set[str] = set()
    for e in run["events"]:
        if not e["applied"]:
            continue
        # A fact restored after its removal (or removed after its addition) is no net change.
        for f in e["added"]:
            if f in removed:
                removed.discard(f)
            else:
                added.add(f)
        for f in e["removed"]:
            if f in added:
                added.discard(f)
            else:
                removed.add(f)
        goals.update(e.get("goals_added", ()))
    return frozenset(added), frozenset(removed), frozenset(goals)


def _complete_at(run: dict, expected: tuple[frozenset[str], frozenset[str], frozenset[str]]) -> int | None:
    """The first episode from which every expected change was in effect (``None``: never)."""
    if not any(expected):
        return None
    partial: dict = {"events": []}
    for e in run["events"]:
        partial["events"].append(e)
        a, r, g = _changes(partial)
        if expected[0] <= a and expected[1] <= r and expected[2] <= g:
            return int(e["episode"])
    return None


def _fmt_facts(facts: frozenset[str]) -> str:
    return ", ".join(sorted(facts)) if facts else "none"


def _revision_facts(st: Stat, pair: str) -> tuple[int, str]:
    """Runs whose net revision is exactly the expected one, and a sentence with the median episode."""
    exp = expected_revision(pair)
    right = sum(_changes(r) == exp for r in st.revisions)
    when = [e for e in (_complete_at(r, exp) for r in st.revisions) if e is not None]
    n_events = [len(r["events"]) for r in st.revisions]
    what = []
    for label, facts in zip(("add", "remove", "goal"), exp, strict=True):
        if facts:
            what.append(f"{label} {_fmt_facts(facts)}")
    wrong = sorted({f for r in st.revisions for part in _changes(r) for f in part
                    if f not in exp[0] | exp[1] | exp[2]})
    text = f"expected: {'; '.join(what) or 'nothing to revise'}; exactly that in {right}/{st.n} runs"
    if when:
        text += (f", in effect from episode {int(np.median(when))} (median; range {min(when)}-{max(when)}, "
                 f"{len(when)} runs)")
    text += f"; revisions per run {min(n_events, default=0)}-{max(n_events, default=0)}"
    if wrong:
        text += f"; other facts changed: {', '.join(wrong)}"
    return right, text


def _route_use(st: Stat, facts: frozenset[str]) -> tuple[int, str]:
    """Runs whose final window uses the added facts at least once per episode on average."""
    per_ep = []
    for r in st.revisions:
        use = r["use"]
        n = sum(use["facts"].get(f, 0) for f in facts)
        per_ep.append(n / max(1, use["final_window"]))
    k = sum(x >= 1.0 for x in per_ep)
    med = float(np.median(per_ep)) if per_ep else 0.0
    return k, f"final route uses {_fmt_facts(facts)} in {k}/{len(per_ep)} runs (median {med:.2f} uses per episode)"


def _revision_row(number: int, pair: str, claim: str, rule: str,
                  judge: Callable[[Data, str, str], tuple[list[bool], list[str]]]) -> Rule:
    """A knowledge-revision row: ``judge(d, learner, config)`` gives the checks and the sentences per learner."""

    def row(d: Data) -> Verdict:
        v = Verdict(number, claim, "not in the paper (its conclusion leaves overcoming wrong knowledge to future "
                    "work; Efthymiadis, Devlin & Kudenko 2016 revise the flag domain's knowledge)", "", NOT_RUN, rule)
        checks, parts = [], []
        for learner in ("sarsa", "dyna"):
            rev = (f"revise-{pair}-{learner}", "revised")
            if rev not in d:
                continue
            c, p = judge(d, learner, f"{pair}-{learner}")
            checks += c
            parts.append(f"{learner}: " + "; ".join(p))
        return _judged(v, checks, ". ".join(parts))

    return row


def _without(d: Data, config: str) -> str:
    parts = [f"{s} {_desc(d[(config, s)])}" for s in ("none", "plan") if (config, s) in d]
    return "without revision: " + ("; ".join(parts) if parts else "not run")


def _judge_impossible(d: Data, learner: str, config: str) -> tuple[list[bool], list[str]]:
    st = d[(f"revise-impossible-transition-{learner}", "revised")]
    right, facts = _revision_facts(st, "impossible-transition")
    checks, parts = [right == st.n], [f"with revision {_desc(st)}", facts, _without(d, config)]
    ref = ("fig3" if learner == "sarsa" else "fig7", "plan")
    if learner == "sarsa" and ref in d:
        ok = st.ret >= 0.95 * d[ref].ret
        checks.append(ok)
        parts.append(f"correct world plan {d[ref].ret:.1f}: within 5 % {'yes' if ok else 'no'}")
    return checks, parts


def _judge_too_long(d: Data, learner: str, config: str) -> tuple[list[bool], list[str]]:
    st = d[(f"revise-plan-too-long-{learner}", "revised")]
    right, facts = _revision_facts(st, "plan-too-long")
    used, route = _route_use(st, expected_revision("plan-too-long")[0])
    return [right == st.n, used == st.n], [f"with revision {_desc(st)}", facts, route, _without(d, config)]


def _judge_missing_goal(d: Data, learner: str, config: str) -> tuple[list[bool], list[str]]:
    st = d[(f"revise-missing-goal-{learner}", "revised")]
    right, facts = _revision_facts(st, "missing-goal")
    return [right == st.n], [f"with goal revision {_desc(st)}", facts, _without(d, config)]


def _judge_wrong_sequence(d: Data, learner: str, config: str) -> tuple[list[bool], list[str]]:
    st = d[(f"revise-wrong-sequence-{learner}", "revised")]
    quiet = sum(not r["events"] for r in st.revisions)
    tried = sorted({f"{'applied' if e['applied'] else 'tried, no plan'}: "
                    + ", ".join([*(f"-{f}" for f in e["removed"]), *(f"+{f}" for f in e["added"]),
                                 *(f"goal {f}" for f in e["goals_added"])])
                    for r in st.revisions for e in r["events"]})
    parts = [f"with revision {_desc(st)}", f"runs with no revision {quiet}/{st.n}"]
    if tried:
        parts.append("revisions made (false evidence): " + "; ".join(tried))
    return [quiet == st.n], [*parts, _without(d, config)]


_REVISION_RULE = (
    "beyond the paper (issue 14), so the verdict is about our expectation. The expected revision is computed from the "
    "data: the world's doors (the map's area adjacency) against the knowledge's next-to facts, and the map's flags "
    "against the goal. Configs revise-<world>-sarsa/-dyna: plan shaping with knowledge revision (Revision()'s "
    "defaults: attempts 2000; revised after any episode with new evidence, 10 runs); none and plan without "
    "revision come from the paper's config of the same world and learner. "
)

REVISION_RULES: list[Rule] = [
    _revision_row(
        23, "impossible-transition", "Knowledge revision, impossible transition: the refuted door is removed and "
        "SARSA no longer fails",
        _REVISION_RULE + "Checks: every run's net revision is exactly the expected one (for each learner), and "
        "SARSA's final return with revision is within 5 % of the correct world's (fig3, plan). agrees if all hold; "
        "partly if some; else disagrees", _judge_impossible),
    _revision_row(
        24, "plan-too-long", "Knowledge revision, plan too long: the roomE-roomB shortcut is added and the final "
        "route uses it",
        _REVISION_RULE + "Checks per learner: every run's net revision is exactly the expected one, and every run's "
        "final window uses an added door at least once per episode on average (steps explained by an action that "
        "needs the fact). agrees if all hold; partly if some; else disagrees", _judge_too_long),
    _revision_row(
        25, "missing-goal", "Knowledge revision, missing goal: goal revision adds the sixth flag to the goal",
        _REVISION_RULE + "Goal revision is on in these configs (Revision(goals=True)). Check per learner: every run "
        "adds exactly the missing goal atom and changes no door. agrees if all hold; partly if some; else "
        "disagrees", _judge_missing_goal),
    _revision_row(
        26, "wrong-sequence", "Knowledge revision, wrong sequence: nothing to revise (the knowledge is right, the "
        "costs are not; see row 13)",
        _REVISION_RULE + "Check per learner: no run revises anything (the doors and goal are right; the plan's "
        "order is costly at the low level, which revision of facts cannot see: row 13's cost-aware plan is the "
        "repair). agrees if it holds; partly if for one learner; else disagrees", _judge_wrong_sequence),
]

#: Extra rows beyond the paper's claims; each a rule over the same data.
EXTRA_RULES: list[Rule] = [_c13, _c14, _c15, _c16, _c17, _c18, _c19, _c20, _c21, _c22, *REVISION_RULES]


def verdicts(d: Data) -> list[Verdict]:
    """Evaluate every claim on the collected data."""
    return [r(d) for r in [*RULES, *EXTRA_RULES]]


def _loaded_runs(d: Data, c: ExperimentConfig) -> tuple[int, int]:
    """``(runs, episodes)`` of config ``c`` as loaded: the fewest over its shapings (0 if none)."""
    stats = [d[(c.name, s)] for s in c.shapings if (c.name, s) in d]
    if len(stats) < len(c.shapings):
        return 0, max((st.episodes for st in stats), default=0)
    return min(st.n for st in stats), min(st.episodes for st in stats)


def write_report(out: str | Path, configs: list[ExperimentConfig], extra: str = "") -> Path:
    """Write ``out/report.md`` from the run files; returns its path.

    The notices at the top (a reduced run, fewer runs than configured) are computed from the
    runs actually loaded, not from the configs.
    """
    out = Path(out)
    d = collect(out, configs)
    loaded = {c.name: _loaded_runs(d, c) for c in configs}
    episodes = max((e for _, e in loaded.values()), default=0)
    lines = [
        "# Reproduction of Grzes & Kudenko, plan-based reward shaping",
        "",
        "Final performance of a run = mean over its last "
        f"{final_window(max(episodes, 1))} episodes; across runs: mean and 95 % Student-t interval (clipped to "
        "[0, 6] for flags). A run collects six flags when its final mean flags is >= 5.5. Learning speed = mean "
        "return over the first 10 % of the episodes. Verdicts follow the rules stated per claim.",
        "",
        "Claims 1-12 are judged on the paper's experiments in the paper's settings: potentials in plan steps "
        "(omega = 1, Fig. 5), the raw potential of terminal states, and the abstract MDP's value function used "
        "directly (mdp = mdp-vi, Section III-B). Rows 13 onwards are beyond the paper: planshape's defaults as "
        "variants, other MDP potentials, the level-effect experiment (our explanation, not the paper's), "
        "sensitivity rows and other map reconstructions.",
        "",
        "Episodes are cut after 10,000 steps: planshape's safeguard, the paper names no limit. The tables count "
        "the episodes that hit it (column \"capped\").",
        "",
    ]
    short = [n for n, (r, _) in loaded.items() if r < next(c.runs for c in configs if c.name == n)]
    if short:
        lines += [
            f"**Fewer runs than configured** ({len(short)} of {len(configs)} configurations, counted from the run "
            "files loaded): " + ", ".join(
                f"{n} {loaded[n][0]} of {next(c.runs for c in configs if c.name == n)}" for n in short
            ) + ". Their verdicts describe the runs loaded.",
            "",
        ]
    # The protocol's runs of a config: the paper's 10, or fewer where the design says so (the sweep's 5).
    design = default_configs()
    protocol = {c.name: min(PAPER_RUNS, design[c.name].runs if c.name in design else PAPER_RUNS) for c in configs}
    reduced = [n for n, (r, e) in loaded.items() if r and (r < protocol[n] or e < 100_000)]
    if reduced:
        lines += [
            f"**A reduced run** ({len(reduced)} of {len(configs)} configurations have fewer than the protocol's runs "
            "(the paper's 10; 5 for the level sweep) or 100,000 episodes loaded): the verdicts below describe these "
            "numbers, not the paper's protocol. `planshape reproduce` without `--quick` runs the full protocol.",
            "",
        ]
    if extra:
        lines += [extra, ""]
    lines += ["## Claims", "", "| # | claim | verdict |", "|---|---|---|"]
    vs = verdicts(d)
    lines += [f"| {v.number} | {v.claim} | **{v.verdict}** |" for v in vs]
    lines.append("")
    for v in vs:
        lines += [
            f"### {v.number}. {v.claim}",
            "",
            f"- Paper: {v.paper}",
            f"- Measured: {v.measured or '(experiment not run)'}",
            f"- Verdict: **{v.verdict}**",
            f"- Rule: {v.rule}",
        ]
        if v.explanation:
            lines.append(f"- Why: {v.explanation}")
        lines.append("")
    figures = sorted((out / "plots").glob("*.png")) if (out / "plots").is_dir() else []
    if figures:
        lines += ["## Figures", ""]
        lines += [f"![{f.stem}](plots/{f.name})" for f in figures]
        lines.append("")
    lines += ["## All experiments", ""]
    for c in configs:
        runs, eps = loaded[c.name]
        settings = f"omega {c.scale}, {'zero' if c.zero_terminal else 'raw'} terminal potential"
        for label, value in (("offset", c.offset), ("Q0", c.q_init)):
            if value != 0.0:
                number = resolve_level(c, value, label)
                settings += f", {label} {value}" + (f" = {number:.2f}" if isinstance(value, str) else "")
        if c.tie_break != "random":
            settings += f", ties to the {c.tie_break} action"
        capped = sum(int(d[(c.name, s)].capped.sum()) for s in c.shapings if (c.name, s) in d)
        lines += [
            f"### {c.name} ({c.figure}; pair {c.pair}, {c.learner}, {runs} of {c.runs} runs loaded x {eps} "
            f"episodes; {settings}; {capped} episodes capped)",
            "",
            "| shaping | runs | final return [95 % CI] | final flags [95 % CI] | final steps | six-flag runs "
            "| capped |",
            "|---|---|---|---|---|---|---|",
        ]
        for s in c.shapings:
            st = d.get((c.name, s))
            if st is None:
                lines.append(f"| {s} | 0 | - | - | - | - | - |")
                continue
            lines.append(
                f"| {s} | {st.n} | {_fmt(st)} | {_fmt(st, 'flags')} | {st.st:.1f} | {st.six}/{st.n} | "
                f"{int(st.capped.sum())} |"
            )
        lines.append("")
    return write_text_atomic(out / "report.md", "\n".join(lines))


__all__ = [
    "EARLY_FRACTION",
    "EXTRA_RULES",
    "REVISION_RULES",
    "RULES",
    "Stat",
    "Verdict",
    "collect",
    "early_window",
    "expected_revision",
    "tie_at_optimum",
    "verdicts",
    "worse",
    "wrong_sequence_steps",
    "write_report",
]
