"""The hybrid Fig. 7 document of the chains study (:mod:`~ernie_rws.studies.hybrid_chains`), written from its files.

A chains folder holds ``attempts.csv`` (every attempt, :data:`~ernie_rws.studies.hybrid_chains.ROW_FIELDS`),
``gaits/<case>_<step>.npz`` (each point's chosen gait: the cheapest converged attempt) and ``walks.json`` (the
MuJoCo walks). :func:`grade` says whether a point is settled: its up-chain, its down-chain and (where computed)
its multi-start's best agree within :data:`~ernie_rws.studies.hybrid_chains.SETTLED_RTOL` in c_et.
:func:`write_document` writes the document from those files alone (no store, no solver), so it regenerates
identically; every number in it is read from them, and every sentence that reads one is chosen by it.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import shutil
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ...errors import ConfigError
from ...files import atomic_write
from ...plots import DPI, new_figure
from ...robot import WHEEL
from ..hybrid_chains import (
    BASELINE,
    CASES,
    DOWN,
    MULTISTART,
    ROW_FIELDS,
    SETTLED_RTOL,
    SOURCE,
    UP,
    ChainPlan,
    ChainStores,
    attempt_rows,
    write_rows,
)
from ..ordering import ORDERING_RTOL
from .markdown import markdown_table

ATTEMPTS, WALKS, DOCUMENT, FIGURE, GAITS = "attempts.csv", "walks.json", "hybrid_fig7.md", "hybrid_fig7.png", "gaits"
WALKED = (("point-mass", 1.0), ("wheel-1", 1.0))  # the gaits walked in MuJoCo (issue 37, item 6)
WALK_RTOL = 0.05  # [-] the walk agrees with the plan when its c_et is within 5 %
LONG_STEP = 1.0  # [-] d_s / l from which a step counts as long (the paper's claim at long steps)
PAPER_LONG_STEP_REDUCTION = 0.20  # [-] the paper: the wheel saves more than 20 % at long steps


@dataclass(frozen=True)
class Stamp:
    """The first line's facts: the command that wrote the document, the commit and the date."""

    command: str
    commit: str
    date: str

    def line(self) -> str:
        return f"Written by `{self.command}` at commit {self.commit} on {self.date}; do not edit by hand."


# -- the rows -------------------------------------------------------------------------------------
def read_rows(path: str | Path) -> list[dict]:
    """The attempts of ``attempts.csv`` with their types (empty cells as None)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("attempts", str(path), f"a chains folder's {ATTEMPTS} (ernie-rws chains --store DIR --out FOLDER writes it)")
    with open(path, encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    if rows and tuple(rows[0]) != ROW_FIELDS:
        raise ConfigError("attempts", str(path), f"a CSV with the columns {', '.join(ROW_FIELDS)}")
    return [_typed(r) for r in rows]


def _typed(r: dict) -> dict:
    def num(x, kind=float):
        return None if x in ("", None) else kind(float(x))

    return {**r, "eta_neg_wheel": float(r["eta_neg_wheel"]), "step": float(r["step"]), "index": num(r["index"], int),
            "success": r["success"] == "True", "cost_of_transport": num(r["cost_of_transport"]), "speed": num(r["speed"]),
            "iterations": num(r["iterations"], int), "solve_time_s": num(r["solve_time_s"])}


# -- the grading ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Verdict:
    """One point (case, step): its value (the cheapest converged c_et, None if nothing converged), which attempt
    that is (``kind``, ``index``), whether it is settled and why not, each source's c_et (None: not converged or not
    computed), and the multi-start's counts (converged, refused, tried; tried 0: not computed)."""

    case: str
    step: float
    value: float | None
    kind: str | None
    index: int | None
    settled: bool
    reason: str
    up: float | None
    down: float | None
    multistart: float | None
    ms_converged: int = 0
    ms_refused: int = 0
    ms_tried: int = 0


def _spread(values: Sequence[float]) -> float:
    return (max(values) - min(values)) / min(values)


def _chain_reason(up: dict | None, down: dict | None, top: bool) -> list[str]:
    """What keeps the chains from agreeing, if anything but their values (``top``: the step is the up-chain's limit)."""
    if up is None and down is None:
        return ["no chain reached this step"]
    reasons = []
    for name, row in (("up", up), ("down", down)):
        if row is None:
            reasons.append(f"no {name}-chain point" + (" (the up-chain's last converged step: the down-chain starts below it)"
                                                       if name == "down" and top else ""))
        elif not row["success"]:
            reasons.append(f"the {name}-chain did not converge ({row['status']})")
    return reasons


def grade(rows: Iterable[dict], case: str, step: float, rtol: float = SETTLED_RTOL) -> Verdict:
    """The verdict of ``case`` at d_s / l ``step`` from the attempts ``rows`` (any, filtered here)."""
    rows = list(rows)
    mine = [r for r in rows if r["case"] == case and abs(r["step"] - step) < 1e-9]
    up = next((r for r in mine if r["kind"] == UP), None)
    down = next((r for r in mine if r["kind"] == DOWN), None)
    ms = [r for r in mine if r["kind"] == MULTISTART]
    ms_ok = [r for r in ms if r["success"]]
    candidates = [r for r in (up, down, *ms_ok) if r is not None and r["success"]]
    best = min(candidates, key=lambda r: r["cost_of_transport"]) if candidates else None
    ms_best = min(ms_ok, key=lambda r: r["cost_of_transport"]) if ms_ok else None
    reasons = _chain_reason(up, down, chain_end(rows, case).limit == step)
    if ms and not ms_ok:
        reasons.append(f"none of the multi-start's {len(ms)} refinements converged")
    values = {name: r["cost_of_transport"] for name, r in (("up", up), ("down", down), ("multi-start", ms_best))
              if r is not None and r["success"]}
    if len(values) >= 2 and _spread(list(values.values())) > rtol:
        lo, hi = min(values, key=values.get), max(values, key=values.get)
        reasons.append(f"{hi} {100 * (values[hi] / values[lo] - 1):.2f} % above {lo}")
    refused = sum(1 for r in ms if r["status"].startswith("seed refused"))
    return Verdict(case, step, None if best is None else best["cost_of_transport"], None if best is None else best["kind"],
                   None if best is None else best["index"], not reasons, "; ".join(reasons),
                   values.get("up"), values.get("down"), values.get("multi-start"), len(ms_ok), refused, len(ms))


def steps_of(rows: Iterable[dict], case: str | None = None) -> list[float]:
    """The chains' and the multi-start's steps of the rows (of ``case``), in order [-]."""
    return sorted({r["step"] for r in rows if r["kind"] != SOURCE and (case is None or r["case"] == case)})


def verdicts(rows: Sequence[dict]) -> dict[tuple[str, float], Verdict]:
    return {(c, s): grade(rows, c, s) for c in cases_of(rows) for s in steps_of(rows, c)}


def cases_of(rows: Iterable[dict]) -> list[str]:
    present = {r["case"] for r in rows}
    return [c.name for c in CASES if c.name in present]


@dataclass(frozen=True)
class ChainEnd:
    """How a case's up-chain ended: its last converged step (None: its first point failed), and the step and status
    of its first failure (None: it reached its ceiling or is still running), and the down-chain's count."""

    case: str
    limit: float | None
    failed_at: float | None
    status: str | None
    down_converged: int
    down_tried: int


def chain_end(rows: Sequence[dict], case: str) -> ChainEnd:
    ups = sorted((r for r in rows if r["case"] == case and r["kind"] == UP), key=lambda r: r["step"])
    limit, failed = None, None
    for r in ups:
        if not r["success"]:
            failed = r
            break
        limit = r["step"]
    downs = [r for r in rows if r["case"] == case and r["kind"] == DOWN]
    return ChainEnd(case, limit, None if failed is None else failed["step"], None if failed is None else failed["status"],
                    sum(r["success"] for r in downs), len(downs))


# -- the export -----------------------------------------------------------------------------------------
def export(plan: ChainPlan, stores: ChainStores, out: str | Path) -> Path:
    """``out/attempts.csv``, ``out/plan.json`` and ``out/gaits/`` (each point's chosen gait) from the stores; returns the CSV's path."""
    out = Path(out)
    path = write_rows(attempt_rows(plan, stores), out / ATTEMPTS)
    write_plan(plan, out)
    rows = read_rows(path)
    for v in verdicts(rows).values():
        if v.value is None:
            continue
        case = next(c for c in plan.cases if c.name == v.case)
        config = plan.target(case, v.step)
        store = getattr(stores, v.kind)
        src = store.search_dir(config) / f"{v.index}.npz" if v.kind == MULTISTART else store.gait_path(config)
        dest = chosen_gait_path(out, v.case, v.step)
        dest.parent.mkdir(parents=True, exist_ok=True)
        if not dest.is_file() or sha256(dest) != sha256(src):
            shutil.copyfile(src, dest)
    return path


def chosen_gait_path(folder: str | Path, case: str, step: float) -> Path:
    return Path(folder) / GAITS / f"{case}_{step:.2f}.npz"


def sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# -- the walks ------------------------------------------------------------------------------------------
def walk_name(case: str, step: float) -> str:
    return f"{case}_{step:.2f}"


def read_walks(folder: str | Path) -> dict:
    path = Path(folder) / WALKS
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}


def write_walks(folder: str | Path, walks: dict) -> Path:
    text = json.dumps(walks, indent=1, sort_keys=True)
    return atomic_write(Path(folder) / WALKS, lambda fh: fh.write(text + "\n"))


def torque_limited(gait) -> list[str]:
    """The motors whose planned torque reaches its limit (Table I: joints, the wheel) somewhere in ``gait``."""
    cfg = gait.config
    out = []
    for j, name in enumerate(gait.actuator_names):
        limit = cfg.wheel_torque_max if name == WHEEL else cfg.joint_torque_max
        if float(abs(gait.u[:, j]).max()) >= limit * (1 - 1e-6):
            out.append(name)
    return out


def walk_figures(measured: dict, gait, fall_mode: str | None) -> dict:
    """What the document reads of a walk: planned and simulated c_et, speeds, half steps walked, a fall, and the motors
    the plan holds at their torque limit (the feedback has no margin there)."""
    keep = ("half_steps_walked", "fell", "stop_reason", "mean_speed", "planned_speed", "cost_of_transport_sim",
            "cost_of_transport_plan_rate_v", "feedback_effort")
    figures = {k: measured[k] for k in keep}
    figures["cost_of_transport_plan"] = float(gait.cost_of_transport)
    figures["failure_mode"] = fall_mode or None
    figures["plan_at_torque_limit"] = torque_limited(gait)
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in figures.items()}


# -- the plan's facts -------------------------------------------------------------------------------------
PLAN = "plan.json"


def write_plan(plan: ChainPlan, folder: str | Path) -> Path:
    """The plan's facts the document states (``plan.json``), so that it regenerates without the command's arguments."""
    facts = {"cases": [c.name for c in plan.cases], "start": plan.start, "step": plan.step, "coarse_from": plan.coarse_from,
             "coarse_step": plan.coarse_step, "multistart_steps": list(plan.multistart_steps), "seeds": plan.seeds, "N": plan.N,
             "intervals": plan.intervals, "cpu_cap": plan.cpu_cap, "ceiling": plan.ceiling, "settled_rtol": SETTLED_RTOL}
    text = json.dumps(facts, indent=1, sort_keys=True)
    return atomic_write(Path(folder) / PLAN, lambda fh: fh.write(text + "\n"))


def read_plan(folder: str | Path) -> dict:
    path = Path(folder) / PLAN
    if not path.is_file():
        raise ConfigError("plan", str(path), f"a chains folder's {PLAN} (written with {ATTEMPTS} by the export)")
    return json.loads(path.read_text(encoding="utf-8"))


# -- the document ---------------------------------------------------------------------------------------------
def _cost(x: float | None) -> str:
    return "-" if x is None else f"{x:.4f}"


def _percent(x: float | None, spec: str = ".1f") -> str:
    if x is None:
        return "-"
    text = f"{100 * x:{spec}}"
    return (text.replace("-", "+") if "+" in spec else text.lstrip("-")) + " %" if float(text) == 0.0 else text + " %"


DISTINCT_RTOL = 1e-5  # [-] two optima of one point whose c_et differ by less are counted as one


def distinct(costs: Iterable[float], rtol: float = DISTINCT_RTOL) -> int:
    """How many distinct values ``costs`` holds, values within ``rtol`` of the last counted one taken as the same."""
    count, last = 0, None
    for c in sorted(costs):
        if last is None or c > last * (1 + rtol):
            count, last = count + 1, c
    return count


def reduction(pm: Verdict | None, w: Verdict | None) -> float | None:
    """1 - c_et(wheel) / c_et(point mass) [-], None unless both have a value."""
    if pm is None or w is None or pm.value is None or w.value is None:
        return None
    return 1.0 - w.value / pm.value


def _label(case: str) -> str:
    return next(c.label() for c in CASES if c.name == case)


def _cost_table(rows: Sequence[dict], graded: dict) -> tuple[str, list[str]]:
    """The c_et table (a row per step) and its notes (why a point is not settled)."""
    cases = cases_of(rows)
    wheels = [c for c in cases if c != BASELINE]
    header = ["d_s/l"]
    for c in cases:
        header += [f"{_label(c)}: c_et", "settled"] + ([f"reduction vs {_label(BASELINE)}"] if c != BASELINE and BASELINE in cases else [])
    notes, table = [], []
    for step in steps_of(rows):
        line = [f"{step:.2f}"]
        for c in cases:
            v = graded.get((c, step))
            if v is None:
                line += ["-", "not computed"] + (["-"] if c in wheels and BASELINE in cases else [])
                continue
            mark = "yes"
            if not v.settled:
                notes.append(f"{len(notes) + 1}. {_label(c)} at d_s/l {step:.2f}: {v.reason}.")
                mark = f"no ({len(notes)})"
            line += [_cost(v.value), mark]
            if c in wheels and BASELINE in cases:
                pm = graded.get((BASELINE, step))
                r = reduction(pm, v)
                both = pm is not None and pm.settled and v.settled
                line.append("-" if r is None else _percent(r) + ("" if both else " (unsettled)"))
        table.append(line)
    return markdown_table(header, table), notes


def _limits_table(rows: Sequence[dict], facts: dict) -> str:
    lines = []
    for c in cases_of(rows):
        end = chain_end(rows, c)
        if end.failed_at is not None:
            how = f"failed at {end.failed_at:.2f} ({end.status})"
        elif end.limit is not None and end.limit >= facts["ceiling"] - facts["step"]:
            how = f"reached Table I's longest step ({facts['ceiling']:.2f}) without a failure"
        else:
            how = "no failure stored (the run did not finish)"
        lines.append([_label(c), "-" if end.limit is None else f"{end.limit:.2f}", how, f"{end.down_converged} of {end.down_tried}"])
    return markdown_table(["case", "limit on the up-chain (last converged d_s/l)", "how the up-chain ended",
                           "down-chain points converged"], lines)


def _multistart_table(rows: Sequence[dict], graded: dict) -> str:
    """One row per multi-start: its sources and refinements converged, refused and distinct (c_et within
    :data:`DISTINCT_RTOL`), its best against the chains'."""
    lines = []
    for (c, step), v in graded.items():
        if not v.ms_tried:
            continue
        sources = [r for r in rows if r["case"] == c and abs(r["step"] - step) < 1e-9 and r["kind"] == SOURCE and r["index"] is not None]
        chains = [x for x in (v.up, v.down) if x is not None]
        vs = "-" if v.multistart is None or not chains else _percent(v.multistart / min(chains) - 1, "+.1f")
        refined = [r["cost_of_transport"] for r in rows if r["case"] == c and abs(r["step"] - step) < 1e-9
                   and r["kind"] == MULTISTART and r["success"]]
        lines.append([_label(c), f"{step:.2f}", f"{sum(r['success'] for r in sources)} of {len(sources)}",
                      str(distinct(r["cost_of_transport"] for r in sources if r["success"])), f"{v.ms_converged} of {v.ms_tried}",
                      str(v.ms_refused), str(distinct(refined)), _cost(v.multistart), _cost(min(chains) if chains else None), vs])
    return markdown_table(["case", "d_s/l", "contact-implicit optima converged", "distinct", "refinements converged",
                           "refused (double support)", "distinct", "best c_et", "chains' cheapest", "best vs chains"], lines)


def ordering_breaks(graded: dict) -> list[str]:
    """Where a value breaks an ordering physics guarantees (the point-mass gait with the wheel idling is a wheel gait of
    the same cost; more regeneration never costs more): that value is then no global optimum."""
    order = [c.name for c in CASES]  # point mass, then the wheels by rising eta_neg
    out = []
    for (case, step), v in sorted(graded.items(), key=lambda kv: (kv[0][1], order.index(kv[0][0]))):
        if v.value is None or case == BASELINE:
            continue
        bounds = [BASELINE] + [c for c in order[1:order.index(case)]]
        for b in bounds:
            other = graded.get((b, step))
            if other is not None and other.value is not None and v.value > other.value * (1 + ORDERING_RTOL):
                out.append(f"- d_s/l {step:.2f}: {_label(case)} {_cost(v.value)} above {_label(b)} {_cost(other.value)} "
                           f"({_percent(v.value / other.value - 1, '.2f')})")
    return out


def longest_settled(graded: dict, wheel: str) -> float | None:
    """The longest d_s / l at which the point mass and ``wheel`` are both settled [-], None if there is none."""
    both = [s for (c, s), v in graded.items() if c == wheel and v.settled and graded.get((BASELINE, s)) is not None
            and graded[(BASELINE, s)].settled]
    return max(both, default=None)


def claim_sentences(graded: dict, wheels: Sequence[str]) -> list[str]:
    """The long-step claim read from the table, one sentence per wheel, each chosen by the data."""
    out = []
    for w in wheels:
        step = longest_settled(graded, w)
        if step is None:
            out.append(f"- {_label(w)}: at no d_s/l are it and the point mass both settled; the table supports no claim for it.")
            continue
        r = reduction(graded[(BASELINE, step)], graded[(w, step)])
        direction = f"costs {_percent(abs(r))} {'less' if r > 0 else 'more'} than the point mass"
        if step < LONG_STEP:
            verdict = (f"that step is shorter than d_s/l {LONG_STEP:.2f}, so the table settles no long step for this wheel and "
                       "cannot confirm or refute the paper's claim there")
        elif r > PAPER_LONG_STEP_REDUCTION:
            verdict = f"the paper's saving of more than {_percent(PAPER_LONG_STEP_REDUCTION, '.0f')} at long steps holds there"
        else:
            verdict = f"the paper's saving of more than {_percent(PAPER_LONG_STEP_REDUCTION, '.0f')} at long steps does not hold there"
        out.append(f"- {_label(w)}: the longest d_s/l at which it and the point mass are both settled is {step:.2f}; there it "
                   f"{direction}; {verdict}.")
    for w in wheels:
        alone = sorted(s for (c, s), v in graded.items() if c == w and v.value is not None
                       and (graded.get((BASELINE, s)) is None or graded[(BASELINE, s)].value is None))
        if alone:
            out.append(f"- {_label(w)} has a converged gait where no attempt of the point mass converged "
                       f"at d_s/l {', '.join(f'{s:.2f}' for s in alone)}: there the comparison is one of "
                       "feasibility, not of cost.")
    return out


def _walks_section(walks: dict) -> list[str]:
    if not walks:
        return ["No walk is stored (`ernie-rws chains ... --simulate` walks them)."]
    lines, sentences = [], []
    for name in sorted(walks):
        w = walks[name]
        if not w.get("walked"):
            lines.append([_label(w["case"]), f"{w['step']:.2f}", "-", "-", "-", "-", w.get("reason", "not walked")])
            continue
        plan, sim = w["cost_of_transport_plan"], w["cost_of_transport_sim"]
        gap = None if sim is None or w["fell"] else sim / plan - 1.0
        within = gap is not None and abs(gap) <= WALK_RTOL
        walked = f"{w['half_steps_walked']} of {w['half_steps']}" + (f" ({w['stop_reason']})" if w["fell"] else "")
        lines.append([_label(w["case"]), f"{w['step']:.2f}", _cost(plan), _cost(sim), _percent(gap, "+.1f"),
                      "-" if gap is None else "yes" if within else "no", walked])
        limited = w.get("plan_at_torque_limit") or []
        held = f" Its plan holds {', '.join(limited)} at the torque limit, leaving the feedback no margin there." if limited else ""
        if gap is None:
            sentences.append(f"The {_label(w['case'])} gait did not complete its walk ({w['stop_reason']}), so its simulated c_et "
                             f"is not compared.{held}")
        else:
            sentences.append(f"Walked, the {_label(w['case'])} gait costs {_percent(abs(gap))} {'more' if gap > 0 else 'less'} than "
                             f"planned: {'within' if within else 'outside'} {_percent(WALK_RTOL, '.0f')}.")
    table = markdown_table(["case", "d_s/l", "planned c_et", "simulated c_et", "simulated vs planned",
                            f"within {_percent(WALK_RTOL, '.0f')}", "half steps walked"], lines)
    return [table, "", *sentences]


def _method(facts: dict) -> str:
    coarse = "" if facts["coarse_from"] is None else (f" (steps of {facts['coarse_step']:g} from d_s/l {facts['coarse_from']:g} "
                                                      "up, to fit the run's time budget)")
    return (f"Each case is solved on the hybrid transcription (single support, {facts['intervals']} Hermite-Simpson intervals, "
            f"the speed free) at fixed d_s/l. The up-chain starts at {facts['start']:g} from the refinement of the contact-implicit "
            f"optimum there (N = {facts['N']}) and climbs in steps of {facts['step']:g}{coarse}, each point warm from its converged "
            "predecessor with its multipliers, until a point does not converge: the last converged step is the case's limit on "
            "this chain. The down-chain goes from that limit back to "
            f"{facts['start']:g}, each point warm from its converged predecessor on the way down. The multi-start refines "
            f"{facts['seeds']} contact-implicit optima (the multi-start search's seeds) at d_s/l "
            f"{', '.join(f'{s:g}' for s in facts['multistart_steps'])} and at each case's limit. Every hybrid solve is capped at "
            f"{facts['cpu_cap']:g} s of IPOPT CPU time. A point is settled when its up-chain, its down-chain and (where computed) "
            f"the multi-start's best converged refinement agree within {_percent(facts['settled_rtol'])} in c_et; its value is the "
            "cheapest converged attempt. A solve that did not converge is reported as such and never gives a value. Settled "
            "means that the starts agree on this one mesh; it is not a grid-convergence grade: the same optima on finer and "
            "graded meshes are in docs/benchmarks/long_step_mesh.md and docs/benchmarks/hybrid_mesh.md.")


def _run_summary(rows: Sequence[dict]) -> str:
    """How many attempts of each kind the folder holds, how many converged, and their solve time."""
    names = {UP: "up-chain", DOWN: "down-chain", SOURCE: "contact-implicit", MULTISTART: "multi-start refinement"}
    parts = []
    for kind in (UP, DOWN, SOURCE, MULTISTART):
        mine = [r for r in rows if r["kind"] == kind]
        if mine:
            parts.append(f"{len(mine)} {names[kind]} solves ({sum(r['success'] for r in mine)} converged)")
    seconds = sum(r["solve_time_s"] or 0.0 for r in rows)
    return f"The folder holds {', '.join(parts)}; IPOPT's wall time over all of them: {seconds / 60:.1f} min."


def document_text(rows: Sequence[dict], walks: dict, facts: dict, stamp: Stamp, figure: str | None = FIGURE) -> str:
    """The document (every number from ``rows``, ``walks`` and ``facts``)."""
    graded = verdicts(rows)
    cost_table, notes = _cost_table(rows, graded)
    wheels = [c for c in cases_of(rows) if c != BASELINE]
    parts = [stamp.line(), "", "# Fig. 7 on the hybrid transcription: continuation chains and a multi-start", "", _method(facts), "",
             _run_summary(rows), "", "## c_et against d_s/l", "",
             "Reduction: 1 - c_et(wheel) / c_et(point mass), positive where the wheel costs less.", "", cost_table, ""]
    if notes:
        parts += ["Why a point is not settled:", "", *notes, ""]
    if figure:
        parts += [f"![c_et and the wheel's reduction against d_s/l]({figure})", ""]
    breaks = ordering_breaks(graded)
    parts += ["## The orderings physics guarantees", ""]
    parts += (["A wheel costs no more than the point mass (the point-mass gait with the wheel idling is a wheel gait of the "
               "same cost), and more regeneration costs no more. Where a value breaks that, it is a local optimum the chains "
               "and the multi-start did not get past:", "", *breaks] if breaks else
              ["Every value keeps the orderings: a wheel costs no more than the point mass, more regeneration no more."])
    parts += ["", "## Each robot's limit on the chains", "", _limits_table(rows, facts), "",
              "## The multi-start", "", _multistart_table(rows, graded), "",
              "## The long-step claim, read from the table", ""]
    if BASELINE in cases_of(rows) and wheels:
        parts += claim_sentences(graded, wheels)
    else:
        parts += ["The table holds no point-mass and wheel pair: no claim is read."]
    parts += ["", f"## The walks in MuJoCo (the walking controller, d_s/l {LONG_STEP:.2f})", "", *_walks_section(walks), ""]
    return "\n".join(parts)


def plot_chains(rows: Sequence[dict], path: str | Path) -> Path:
    """Fig. 7 in its style: c_et per case against d_s/l (top), the wheels' reductions (bottom); unsettled points hollow."""
    graded = verdicts(rows)
    fig = new_figure((6.4, 6.4))
    top, bottom = fig.subplots(2, 1, sharex=True)
    for c in cases_of(rows):
        pts = sorted((s, v) for (cc, s), v in graded.items() if cc == c and v.value is not None)
        line, = top.plot([s for s, _ in pts], [v.value for _, v in pts], "-", label=_label(c))
        _markers(top, [(s, v.value, v.settled) for s, v in pts], line.get_color())
        if c != BASELINE:
            red = [(s, reduction(graded.get((BASELINE, s)), v), v.settled and graded.get((BASELINE, s), v).settled) for s, v in pts]
            red = [(s, 100 * r, ok) for s, r, ok in red if r is not None]
            bottom.plot([s for s, _, _ in red], [r for _, r, _ in red], "-", color=line.get_color(), label=_label(c))
            _markers(bottom, red, line.get_color())
    top.set_yscale("log")
    top.set_ylabel("c_et [-]")
    bottom.set_ylabel("reduction vs point mass [%]")
    bottom.axhline(0.0, color="0.5", lw=0.8)
    bottom.set_xlabel("d_s / l [-]")
    top.legend(fontsize=8)
    top.set_title("hybrid transcription (filled: settled, hollow: not settled)", fontsize=9)
    path = Path(path)
    fig.savefig(path, dpi=DPI)
    return path


def _markers(ax, points, color) -> None:
    for s, y, settled in points:
        ax.plot([s], [y], "o", ms=4, color=color, mfc=color if settled else "white")


def write_document(folder: str | Path, document: str | Path, stamp: Stamp, figure: bool = True) -> Path:
    """The document from ``folder``'s files (``attempts.csv``, ``plan.json``, ``walks.json``), and its figure beside it."""
    folder, document = Path(folder), Path(document)
    rows = read_rows(folder / ATTEMPTS)
    name = None
    if figure and rows:
        name = plot_chains(rows, document.parent / FIGURE).name
    text = document_text(rows, read_walks(folder), read_plan(folder), stamp, name)
    return atomic_write(document, lambda fh: fh.write(text))
