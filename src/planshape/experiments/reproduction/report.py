"""The reproduction report: the paper's claims, our numbers, and a verdict per claim.

Final performance of a run is its mean over the last :func:`~planshape.experiments.stats.final_window`
episodes (1,000 for full-length runs). Over runs we report the mean and a 95 % Student-t
interval. A run "collects six flags" when its final mean flags is >= 5.5.

Every verdict is computed from the numbers by the rule written next to it in
:data:`RULES` (and printed in the report); ``agrees`` / ``partly`` / ``disagrees``, or
``not run`` when an experiment the claim needs was not selected.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from planshape.experiments.reproduction.configs import ExperimentConfig
from planshape.experiments.reproduction.runner import load_run
from planshape.experiments.stats import final_mean, final_window, t_interval
from planshape.fileio import write_text_atomic

SIX = 5.5
AGREES, PARTLY, DISAGREES, NOT_RUN = "agrees", "partly", "disagrees", "not run"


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
            rets, fls, sts, aucs, visits = [], [], [], [], []
            for r in range(c.runs):
                a = load_run(out / "runs" / c.name / s / f"run{r}.npz")
                if a is None:
                    continue
                rets.append(final_mean(a["env_return"]))
                fls.append(final_mean(a["flags"]))
                sts.append(final_mean(a["steps"]))
                aucs.append(a["env_return"].mean())
                if "entries" in a:
                    visits.append(
                        {"abstract": int(a["visited_abstract"].sum()), "states": int(a["visited_states"].sum())}
                    )
            if rets:
                data[(c.name, s)] = Stat(np.array(rets), np.array(fls), np.array(sts), float(np.mean(aucs)), visits)
    return data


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
    lo, hi = t_interval(arr)
    return f"{arr.mean():.1f} [{lo:.1f}, {hi:.1f}]"


def _desc(s: Stat) -> str:
    return f"return {_fmt(s)}, flags {s.fl:.2f}, steps {s.st:.0f}, 6-flag runs {s.six}/{s.n}"


def _grade(passed: int, total: int) -> str:
    if passed == total:
        return AGREES
    return PARTLY if passed > 0 else DISAGREES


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
        "agrees if plan and composed each have >= 1 six-flag run and none/mdp/flags have none; partly if at "
        "least one of plan/composed has a six-flag run and has more of them than every other shaping; else disagrees"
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
    if six["plan"] > 0 and six["composed"] > 0 and others == 0:
        v.verdict = AGREES
    elif max(six["plan"], six["composed"]) > others:
        v.verdict = PARTLY
    else:
        v.verdict = DISAGREES
    if v.verdict != AGREES:
        v.explanation = (
            f"plan {six['plan']}, composed {six['composed']} six-flag runs; the best other shaping has {others}."
        )
    return v


def _c3(d: Data) -> Verdict:
    rule = "agrees if mdp's mean final return is below both plan's and flags'; partly if below one; else disagrees"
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
    v.measured = f"final return mdp {_fmt(m)}, plan {_fmt(p)}, flags {_fmt(f)}"
    v.verdict = _grade(int(m.ret < p.ret) + int(m.ret < f.ret), 2)
    if v.verdict != AGREES:
        v.explanation = (
            f"mdp ({m.ret:.1f}) is not below "
            + " and ".join(n for n, s in (("plan", p), ("flags", f)) if m.ret >= s.ret)
            + f" (plan {p.ret:.1f}, flags {f.ret:.1f})."
        )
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
    v.measured = (
        f"run 0: {m[0]['abstract']} vs {p[0]['abstract']} abstract ({m[0]['states']} vs "
        f"{p[0]['states']} low-level); mean over {len(m)} runs {ma:.0f} vs {pa:.0f} "
        f"({ms:.0f} vs {ps:.0f}); ratio {ratio:.2f}"
    )
    v.verdict = AGREES if 1.5 <= ratio <= 2.5 else (PARTLY if ratio > 1.1 else DISAGREES)
    if v.verdict != AGREES:
        v.explanation = f"mdp enters {ratio:.2f} times as many abstract states as plan, not about 2."
    return v


def _c5(d: Data) -> Verdict:
    rule = "agrees if |mean final flags - 5.4| <= 0.3; partly if <= 0.8; else disagrees"
    v = Verdict(5, "Dyna-Q, no shaping: 5.4 flags on average", "5.4 flags on average over 10 runs", "", NOT_RUN, rule)
    if not _need(d, ("fig7", "none")):
        return v
    s = d[("fig7", "none")]
    v.measured = f"flags {_fmt(s, 'flags')}; {_desc(s)}"
    gap = abs(s.fl - 5.4)
    v.verdict = AGREES if gap <= 0.3 else (PARTLY if gap <= 0.8 else DISAGREES)
    if v.verdict != AGREES:
        v.explanation = f"mean final flags {s.fl:.2f} differs from 5.4 by {gap:.2f}."
    return v


def _c6(d: Data) -> Verdict:
    rule = (
        "two parts: (a) plan and composed have six flags in every run; (b) the area under the mean return curve "
        "of each of composed, mdp and plan exceeds that of none and flags. agrees if both hold; partly if one; "
        "else disagrees"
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
    a = s["plan"].six == s["plan"].n and s["composed"].six == s["composed"].n
    b = min(s[n].auc for n in ("composed", "mdp", "plan")) > max(s["none"].auc, s["flags"].auc)
    v.measured = (
        f"six-flag runs plan {s['plan'].six}/{s['plan'].n}, composed {s['composed'].six}/{s['composed'].n}; "
        "mean return over the whole run " + ", ".join(f"{n} {s[n].auc:.1f}" for n in names)
    )
    v.verdict = _grade(int(a) + int(b), 2)
    if v.verdict != AGREES:
        v.explanation = ("not every plan/composed run reaches six flags. " if not a else "") + (
            "an uninformed shaping has a larger area under the return curve than an informed one." if not b else ""
        )
    return v


def _c7(d: Data) -> Verdict:
    rule = (
        "for each learner with plan shaping: the plan-too-long world's final steps are below the correct "
        "world's, and its final return is at least the correct world's minus 30 (5 % of 600). agrees if both "
        "hold for every learner run; partly if at least one of the checks holds; else disagrees"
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
        steps_ok, ret_ok = a.st < b.st, a.ret >= b.ret - 30
        checks += int(steps_ok) + int(ret_ok)
        parts.append(f"{lr}: steps {a.st:.1f} vs correct {b.st:.1f}, return {a.ret:.1f} vs {b.ret:.1f}")
        if not steps_ok:
            expl.append(f"{lr} uses {a.st:.1f} steps, not fewer than {b.st:.1f} in the correct world")
        if not ret_ok:
            expl.append(f"{lr}'s return {a.ret:.1f} is more than 30 below {b.ret:.1f}")
    v.measured = "; ".join(parts)
    v.verdict = _grade(checks, 2 * len(pairs))
    v.explanation = "; ".join(expl) + ("." if expl else "")
    return v


def _c8(d: Data) -> Verdict:
    rule = (
        "three checks: (a) SARSA plan's final return is at least 100 below SARSA plan in the correct world; "
        "(b) Dyna-Q plan's final flags >= 5.5 (close to optimum); (c) Dyna-Q plan's final return exceeds none's "
        "and flags'. agrees if all hold; partly if some; else disagrees"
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
    a, b, c = sp.ret <= cp.ret - 100, dp.fl >= SIX, dp.ret > max(dn.ret, df.ret)
    v.measured = (
        f"SARSA plan {sp.ret:.1f} vs correct {cp.ret:.1f}; Dyna-Q plan {_desc(dp)}; Dyna-Q none "
        f"{dn.ret:.1f}, flags {df.ret:.1f}"
    )
    v.verdict = _grade(int(a) + int(b) + int(c), 3)
    expl = []
    if not a:
        expl.append(f"SARSA plan keeps {sp.ret:.1f} of the correct world's {cp.ret:.1f}")
    if not b:
        expl.append(f"Dyna-Q plan ends with {dp.fl:.2f} flags")
    if not c:
        expl.append(f"Dyna-Q plan ({dp.ret:.1f}) does not beat none ({dn.ret:.1f}) and flags ({df.ret:.1f})")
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
        "for each experiment with the five shapings, the shaping with the best mean final return is plan or "
        "composed (ties count for plan-based). agrees if in every experiment; partly if in at least half; "
        "else disagrees"
    )
    v = Verdict(
        11,
        "Overall: with plan-based shaping the learners do best, even when the plan is wrong",
        "RL performs best with STRIPS-based shaping even with wrong plans",
        "",
        NOT_RUN,
        rule,
    )
    configs = sorted({c for c, s in d if (c, "plan") in d and (c, "none") in d})
    if not configs:
        return v
    good, parts = 0, []
    for c in configs:
        stats = {s: st for (cc, s), st in d.items() if cc == c}
        best = max(st.ret for st in stats.values())
        winner = max(stats, key=lambda s: stats[s].ret)
        ok = max(stats.get("plan", stats["none"]).ret, stats["composed"].ret if "composed" in stats else -1) >= best
        good += int(ok)
        parts.append(f"{c}: {winner} ({best:.1f})")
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
    if not checks:
        return v
    v.measured = "; ".join(parts)
    v.verdict = _grade(sum(checks), len(checks))
    if v.verdict != AGREES:
        v.explanation = f"{sum(checks)} of {len(checks)} checks hold."
    return v


def _recheck(number: int, title: str, paper: str, rule: str, claims: list[Rule],
             view: Callable[[Data], Data | None]) -> Rule:
    """A row that re-evaluates some claims, by their own rules, on a view of the data."""

    def rule_fn(d: Data) -> Verdict:
        v = Verdict(number, title, paper, "", NOT_RUN,
                    rule + ". agrees if all re-checked claims agree; partly if at least one does; else disagrees")
        data = view(d)
        if not data:
            return v
        sub = [c(data) for c in claims]
        if any(x.verdict == NOT_RUN for x in sub):
            return v
        v.measured = "; ".join(f"claim {x.number}: {x.verdict} ({x.measured})" for x in sub)
        v.verdict = _grade(sum(x.verdict == AGREES for x in sub), len(sub))
        if v.verdict != AGREES:
            v.explanation = " ".join(f"Claim {x.number}: {x.explanation}" for x in sub if x.explanation)
        return v

    return rule_fn


def _as_fig3(config: str) -> Callable[[Data], Data]:
    """The runs of another SARSA config, seen as if they were fig3's."""
    return lambda d: {("fig3", s): st for (c, s), st in d.items() if c == config}


def _mdp_return_as_mdp(d: Data) -> Data | None:
    if ("fig3-mdp-return", "mdp-return") not in d:
        return None
    view = {k: st for k, st in d.items() if k[0] == "fig3"}
    view[("fig3", "mdp")] = d[("fig3-mdp-return", "mdp-return")]
    return view


_c14 = _recheck(
    14,
    "Claims 1-3 again with the paper's raw terminal potential (SARSA)",
    "the paper does not zero the potential of terminal states",
    "claims 1-3 re-evaluated on SARSA runs with the paper's raw terminal potential (config fig3-raw-terminal, "
    "zero_terminal=False: Phi of the goal state is not zeroed)",
    [_c1, _c2, _c3],
    _as_fig3("fig3-raw-terminal"),
)
_c15 = _recheck(
    15,
    "Claims 1-3 again with unscaled potentials, omega = 1 (SARSA)",
    "the paper scales the MDP potential so that neighbouring states differ by one, like plan steps",
    "claims 1-3 re-evaluated on SARSA runs with omega = 1 (config fig3-unscaled: potentials in plan steps, "
    "not scaled to the maximum return 600)",
    [_c1, _c2, _c3],
    _as_fig3("fig3-unscaled"),
)
_c16 = _recheck(
    16,
    "Claims 2-4 with an abstract MDP that pays per flag on arrival in roomD (SARSA)",
    "the paper's abstract MDP rewards entering the abstract goal state; its exact form is not given",
    "claims 2-4 re-evaluated with the mdp shaping replaced by the abstract MDP of the maze's own reward "
    "(config fig3-mdp-return: the episode may end in roomD, 100 per flag, gamma 0.99; the other shapings from "
    "fig3); this tests our explanation of claims 2-4, not a claim of the paper",
    [_c2, _c3, _c4],
    _mdp_return_as_mdp,
)


#: Extra rows beyond the paper's claims; each a rule over the same data.
EXTRA_RULES: list[Rule] = [_c13, _c14, _c15, _c16]


def verdicts(d: Data) -> list[Verdict]:
    """Evaluate every claim on the collected data."""
    return [r(d) for r in [*RULES, *EXTRA_RULES]]


def write_report(out: str | Path, configs: list[ExperimentConfig], extra: str = "") -> Path:
    """Write ``out/report.md`` from the run files; returns its path."""
    out = Path(out)
    d = collect(out, configs)
    lines = [
        "# Reproduction of Grzes & Kudenko, plan-based reward shaping",
        "",
        "Final performance of a run = mean over its last "
        f"{final_window(max(c.episodes for c in configs))} episodes; across runs: mean and 95 % Student-t interval. "
        "A run collects six flags when its final mean flags is >= 5.5. Verdicts follow the rules stated per claim.",
        "",
    ]
    reduced = [c.name for c in configs if c.runs < 10 or c.episodes < 100_000]
    if reduced:
        lines += [
            f"**A reduced run** ({len(reduced)} of {len(configs)} configurations have fewer than the paper's 10 runs "
            "or 100,000 episodes): the verdicts below describe these numbers, not the paper's protocol. "
            "`planshape reproduce` without `--quick` runs the full protocol.",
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
        lines += [
            f"### {c.name} ({c.figure}; pair {c.pair}, {c.learner}, {c.runs} runs x {c.episodes} episodes)",
            "",
            "| shaping | runs | final return [95 % CI] | final flags [95 % CI] | final steps | six-flag runs |",
            "|---|---|---|---|---|---|",
        ]
        for s in c.shapings:
            st = d.get((c.name, s))
            if st is None:
                lines.append(f"| {s} | 0 | - | - | - | - |")
                continue
            lines.append(f"| {s} | {st.n} | {_fmt(st)} | {_fmt(st, 'flags')} | {st.st:.1f} | {st.six}/{st.n} |")
        lines.append("")
    return write_text_atomic(out / "report.md", "\n".join(lines))


__all__ = ["RULES", "EXTRA_RULES", "Stat", "Verdict", "collect", "verdicts", "wrong_sequence_steps", "write_report"]
