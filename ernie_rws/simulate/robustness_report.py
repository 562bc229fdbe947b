"""The report section "Does the wheel make walking more robust?" from a trial store (issue 18), its
survival figure, and the Floquet multipliers of every case.

:func:`write_robustness_report` reads only the store (and ``floquet.json`` beside it if present): writing
the report never simulates. :func:`floquet_cases` computes the multipliers of every case into
``floquet.json`` (resumable per case).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..result import GaitResult
from .robustness import (
    CONTROLLERS,
    MODEL_ERRORS,
    UNITS,
    SweepPlan,
    TrialStore,
    build_cases,
    margins,
    survival,
)
from .stability import BOOTSTRAP, NEWTON_TOL, STEP_RATIO, floquet_multipliers, regression_multipliers

NAMES = {"point_mass": "point mass", "wheel_plan": "wheel following its plan", "wheel_balance": "wheel balancing",
         "wheel_phase": "wheel on the phase rate"}
FIGURE = "robustness_survival.png"
FLOQUET_FIGURE = "robustness_floquet.png"
FIT_FILE = "floquet_fit.json"


def floquet_cases(gaits: dict[str, GaitResult], out: Path, progress=print) -> Path:
    """Floquet multipliers (``stability.floquet_multipliers``) of every case of ``gaits`` into ``out/floquet.json``."""
    return _per_case(gaits, Path(out) / "floquet.json", "Floquet", floquet_multipliers, floquet_record, progress)


def floquet_fit_cases(gaits: dict[str, GaitResult], out: Path, progress=print) -> Path:
    """Floquet multipliers from least-squares fits of the stride map (``stability.regression_multipliers``) of every
    case of ``gaits`` into ``out/floquet_fit.json``."""
    return _per_case(gaits, Path(out) / FIT_FILE, "Floquet (fit)", regression_multipliers, fit_record, progress)


def _per_case(gaits, path: Path, what: str, compute, record, progress) -> Path:
    """``record(compute(gait, **walker options))`` of every case into the JSON file ``path``, resumable per case (a
    case already in the file is skipped); a fall is recorded as ``{"error": ...}``, not raised."""
    path.parent.mkdir(parents=True, exist_ok=True)
    done = json.loads(path.read_text()) if path.exists() else {}
    for case in build_cases(gaits, SweepPlan()):
        key = TrialStore.case_key(case.label, case.controller)
        if key in done:
            continue
        progress(f"{what}: {key}")
        try:
            result = compute(case.gait, progress=progress, **case.walker_options())
        except Exception as exc:  # a fall is a result here: recorded, not raised
            done[key] = {"error": str(exc)}
        else:
            done[key] = record(result)
        path.write_text(json.dumps(done, indent=1))
    return path


def _pairs(multipliers) -> list[list[float]]:
    """Complex multipliers as JSON: [real, imaginary] pairs."""
    return [[float(z.real), float(z.imag)] for z in multipliers]


def _listed(pairs) -> str:
    """The multipliers of modulus above 0.05, from their [real, imaginary] pairs, for a table cell."""
    mult = [complex(a, b) for a, b in pairs]
    return ", ".join(f"{z.real:.3f}{z.imag:+.3f}i" if abs(z.imag) > 1e-6 else f"{z.real:.3f}" for z in mult if abs(z) > 0.05)


def fit_record(r) -> dict:
    """A ``stability.RegressionResult`` as the JSON record of ``floquet_fit.json``."""
    return {"fits": [{"scale": f.scale, "multipliers": _pairs(f.multipliers), "max_modulus": f.max_modulus,
                      "modulus_ci": list(f.modulus_ci), "r2": list(map(float, f.r2)), "r2_all": f.r2_all, "samples": f.samples,
                      "falls": f.falls} for f in r.fits],
            "spread": r.spread, "residual_x0": r.residual_x0, "residual": r.residual,
            "fixed_point_stop": r.fixed_point_stop, "bootstrap": BOOTSTRAP, "coordinates": list(r.coordinates)}


def floquet_record(f) -> dict:
    """A ``stability.FloquetResult`` as the JSON record of ``floquet.json``."""
    return {"multipliers": _pairs(f.multipliers), "multipliers_fine": _pairs(f.multipliers_fine),
            "max_modulus": f.max_modulus, "max_modulus_fine": f.max_modulus_fine, "spread": f.spread,
            "residual": f.residual, "residuals": f.residuals, "newton_tol": NEWTON_TOL, "converged": f.converged,
            "newton_stop": f.newton_stop,
            "steps": list(map(float, f.steps)), "step_ratio": STEP_RATIO, "coordinates": list(f.coordinates)}


def _f(x, fmt=".3g"):
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def _mm(x):
    return "n/a" if x is None else f"{1e3 * x:.0f}"


def _steps(heights) -> str:
    """The step heights of a plan in words: a range in increments, or the single height (a plan of one step)."""
    if len(heights) == 0:
        return "none"
    if len(heights) == 1:
        return f"{_mm(heights[0])} mm only"
    return f"{_mm(min(heights))}-{_mm(max(heights))} mm in {_mm(np.diff(heights).min())} mm increments"


def _cases(store: TrialStore) -> list[tuple[str, str]]:
    order = list(CONTROLLERS)
    return sorted(store.cases(), key=lambda c: (c[0], order.index(c[1])))


def write_robustness_report(store: TrialStore, out_dir: Path, plan: SweepPlan | None = None, reduced: bool = False,
                            grid: str | None = None, baseline: TrialStore | None = None) -> Path:
    """``out_dir/robustness.md`` and its figures from the trials in ``store``; returns the markdown's path. ``grid``: the
    name of the plan in ``robustness.GRIDS``; ``baseline``: another controller's store, compared on the same trials."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cases = _cases(store)
    L = _intro(store, cases, plan, reduced, grid)
    for section in (_rough_section, _margins_section, _model_errors_section, _energy_section):
        L += section(store, cases)
    L += _floquet_section(out)
    L += _floquet_fit_section(out)
    if baseline is not None:
        L += comparison_section(store, baseline, cases)
    _plot_survival(store, cases, out / FIGURE)
    L += ["", f"![Survival over rough terrain and steps]({FIGURE})", ""]
    path = out / "robustness.md"
    path.write_text("\n".join(L))
    return path


SIGMA_TARGET, SURVIVAL_TARGET = 0.005, 0.9  # issue 40: at sigma 5 mm at least 90 of 100 seeds walk
STEP_TARGET = 0.020  # [m] issue 40: a 20 mm step down and a 20 mm step up walked
PUSH_FACTOR = 2.0  # issue 40: push margins at least twice today's best at every phase


def comparison_section(store: TrialStore, baseline: TrialStore, cases) -> list[str]:
    """This store's controller against ``baseline``'s (the hzd controller's committed run) on the same trials (the
    same trial keys), and issue 40's targets read from this store."""
    L = ["", "### The same trials under the virtual-constraint (hzd) and the QP controllers", "",
         ("Each row counts only trials walked by both (the same trial key: kind, magnitude, phase, seed); the hzd "
          f"column from the baseline store `{baseline.root.name}/trials.jsonl`. Margins as above, on this grid's points."), "",
         "| case | controller | disturbance | phase | hzd | qp | trials |", "|---|---|---|---|---|---|---|"]
    for lab, c in cases:
        mine = store.of_case(lab, c)
        keys = {r["trial_key"] for r in mine}
        base = [r for r in baseline.of_case(lab, c) if r["trial_key"] in keys]
        both = {r["trial_key"] for r in base}
        mine = [r for r in mine if r["trial_key"] in both]
        for sigma in sorted({r["magnitude"] for r in mine if r["kind"] == "rough"}):
            a, b = survival(base, sigma), survival(mine, sigma)
            L.append(f"| {lab} | {NAMES.get(c, c)} | rough sigma {1e3 * sigma:.0f} mm: survived | - | {a.k}/{a.n} | {b.k}/{b.n} | {b.n} |")
        for kind in ("step_down", "step_up"):
            a, b = margins(base, kind), margins(mine, kind)
            if b.trials:
                L.append(f"| {lab} | {NAMES.get(c, c)} | {kind.replace('_', ' ')} margin [mm] | - | {a.text(1e3)} | {b.text(1e3)} | {b.trials} |")
        for kind in ("push_forward", "push_backward"):
            for ph in sorted({r["phase"] for r in mine if r["kind"] == kind}):
                a, b = margins(base, kind, ph), margins(mine, kind, ph)
                L.append(f"| {lab} | {NAMES.get(c, c)} | {kind.replace('_', ' ')} margin [N s] | {ph:g} | {a.text()} | {b.text()} | {b.trials} |")
    return L + _targets(store, baseline, cases)


def _targets(store: TrialStore, baseline: TrialStore, cases) -> list[str]:
    """Issue 40's targets, each met, missed or not determined by this store's trials."""
    L = ["", "### Issue 40's targets on this grid", "",
         (f"Rough terrain: met if the 95 % interval of the survival at sigma {1e3 * SIGMA_TARGET:.0f} mm lies at or above "
          f"{SURVIVAL_TARGET:g}, missed if below. Steps: the {1e3 * STEP_TARGET:.0f} mm trials walked. Pushes: the margin at "
          f"least {PUSH_FACTOR:g} times today's best (the largest of the baseline's controllers on the baseline's full grid) "
          "at that phase; missed where a push at or below that fell; not determined where the first fall lies above it "
          "(or none fell) and the margin below it (the grid's points are 2.5 N s apart)."), "",
         "| case | controller | target | measured | verdict |", "|---|---|---|---|---|"]
    best = _best_push_margins(baseline)
    for lab, c in cases:
        recs = store.of_case(lab, c)
        sv = survival(recs, SIGMA_TARGET)
        if sv.n:
            verdict = "met" if sv.ci[0] >= SURVIVAL_TARGET else ("missed" if sv.ci[1] < SURVIVAL_TARGET else "not determined")
            L.append(f"| {lab} | {NAMES.get(c, c)} | sigma {1e3 * SIGMA_TARGET:.0f} mm: >= {SURVIVAL_TARGET:.0%} walk | "
                     f"{sv.k}/{sv.n} (95 % CI {sv.ci[0]:.2f}-{sv.ci[1]:.2f}) | {verdict} |")
        for kind in ("step_down", "step_up"):
            rows = [r for r in recs if r["kind"] == kind and abs(r["magnitude"] - STEP_TARGET) < 1e-9]
            if rows:
                ok = all(r["survived"] for r in rows)
                L.append(f"| {lab} | {NAMES.get(c, c)} | {1e3 * STEP_TARGET:.0f} mm {kind.replace('_', ' ')} walked | "
                         f"{'walked' if ok else 'fell (' + rows[0]['fall_mode'] + ')'} | {'met' if ok else 'missed'} |")
        for (kind, ph), target in sorted(best.items()):
            m = margins(recs, kind, ph)
            if not m.trials:
                continue
            need = PUSH_FACTOR * target
            # missed only where a magnitude at or below the target fell; between the grid's points it is not known
            verdict = "met" if m.contiguous >= need else ("missed" if m.first_fall is not None and m.first_fall <= need
                                                          else "not determined")
            L.append(f"| {lab} | {NAMES.get(c, c)} | {kind.replace('_', ' ')} at {ph:g}: >= {need:g} N s "
                     f"({PUSH_FACTOR:g} x {target:g}) | {m.text()} | {verdict} |")
    return L


def _best_push_margins(baseline: TrialStore) -> dict:
    """(kind, phase) -> the largest contiguous push margin [N s] of the baseline's controllers."""
    best: dict = {}
    for lab, c in baseline.cases():
        recs = baseline.of_case(lab, c)
        for kind in ("push_forward", "push_backward"):
            for ph in {r["phase"] for r in recs if r["kind"] == kind}:
                m = margins(recs, kind, ph)
                best[(kind, ph)] = max(best.get((kind, ph), 0.0), m.contiguous)
    return best


def _grid_words(plan: SweepPlan, reduced: bool, grid: str | None) -> str:
    """The grid run in words, with the plan's model errors (or that none were walked)."""
    if grid == "qp":
        name = ("the QP run's grid `QP_PLAN` of `ernie_rws/simulate/robustness.py` (points of the issue's full grids, so "
                "that the baseline's trials answer for the same points), every case under the whole-body QP controller "
                "(`--controller qp`, `ernie_rws/simulate/qp.py`, its default `QPGains`)")
    elif reduced:
        name = ("the **reduced** grid `REDUCED_PLAN` of `ernie_rws/simulate/robustness.py`, not the issue's "
                "full grids (which are `SweepPlan()`'s defaults and the CLI's without `--reduced`)")
    else:
        name = "the issue's full grids (`SweepPlan()`)"
    errors = ("model errors: none walked" if not set(MODEL_ERRORS) & set(plan.kinds) else
              f"model errors torso mass {', '.join(f'{x:+.0%}' for x in plan.torso_mass)}, CoM offsets "
              f"{', '.join(f'{1e3 * x:+.0f} mm' for x in plan.com_offsets)}, mu {', '.join(f'{x:g}' for x in plan.friction)}, "
              f"rate noise {', '.join(f'{x:g}' for x in plan.rate_noise)} rad/s, delays {', '.join(f'{1e3 * x:g}' for x in plan.delays)} ms "
              f"(each for the whole walk, {plan.settle + plan.survive} half steps from the plan's touchdown state)")
    return (f"Grid run: {name}: steps {_steps(plan.step_heights)}, survive {plan.survive} half steps; pushes "
            f"{', '.join(f'{p:g}' for p in plan.push_impulses)} N s at phases {', '.join(f'{p:g}' for p in plan.push_phases)}; "
            f"rough terrain sigma {', '.join(_mm(s) for s in plan.rough_sigmas)} mm, {plan.rough_half_steps} half steps per "
            f"trial; {errors}. A grid point missing below was not walked (the run's time limit).")


def _intro(store: TrialStore, cases, plan: SweepPlan | None, reduced: bool, grid: str | None = None) -> list[str]:
    L = ["## Does the wheel make walking more robust?", ""]
    L += [("Every trial of a grid, not a bisection: each row below counts trials that were all walked, each with its "
           "outcome and failure mode stored in `trials.jsonl` (resumable). A trial starts from the case's settled walk "
           "(the mid-stance section of half step 10, on flat ground) and must walk the stated number of half steps "
           "after the disturbance without a fall. Falls: hip under 0.35 m, torso pitch beyond 0.3 rad, stance-foot slip "
           "over 5 mm or lift-off over 2 mm (both from 10 ms after touchdown), a knee 0.02 rad beyond its stop, a "
           "swing-foot scuff before mid-swing lasting 50 ms, no touchdown within 3 planned half steps, a half step "
           "under half the plan's length, a wheel beyond twice its rate limit. The terrain is MuJoCo mocap tiles that "
           "the feet really collide with (`tests/test_simulate_terrain.py`)."), ""]
    trials_run = sum(len(store.of_case(*c)) for c in cases)
    L += [f"Cases: {', '.join(f'{lab} ({NAMES.get(c, c)})' for lab, c in cases)}; {trials_run} trials in the store."]
    if plan is not None:
        L += ["", _grid_words(plan, reduced, grid)]
    return L


def _rough_section(store: TrialStore, cases) -> list[str]:
    sigmas = sorted({r["magnitude"] for c in cases for r in store.of_case(*c) if r["kind"] == "rough"})
    L = ["", "### Random rough terrain", "",
         "Every foothold at a height drawn from N(0, sigma), independently; survival fraction with its exact 95 % "
         "(Clopper-Pearson) interval; mean half steps walked (a survivor counts its whole walk); failure modes.", "",
         "| case | controller | sigma [mm] | survived | fraction | 95 % CI | mean half steps | failure modes |", "|---|---|---|---|---|---|---|---|"]
    for lab, c in cases:
        recs = store.of_case(lab, c)
        for s in sigmas:
            sv = survival(recs, s)
            if sv.n == 0:
                continue
            modes = ", ".join(f"{k} {v}" for k, v in sorted(sv.modes.items(), key=lambda kv: -kv[1])) or "-"
            L.append(f"| {lab} | {NAMES.get(c, c)} | {1e3 * s:.0f} | {sv.k}/{sv.n} | {sv.fraction:.2f} | "
                     f"{sv.ci[0]:.2f}-{sv.ci[1]:.2f} | {sv.mean_half_steps:.1f} | {modes} |")
    return L


def _margins_section(store: TrialStore, cases) -> list[str]:
    L = ["", "### Step and push margins", "",
         ("The margin is the largest magnitude up to which every trial of the grid survived; where a larger one "
          "survived too (survival is not monotone) it is given in brackets; '>= x' means the grid's top x survived "
          "with every trial below it; then the first magnitude that fell and how."), "",
         "| case | controller | disturbance | phase | margin | first fall | its mode | trials |", "|---|---|---|---|---|---|---|---|"]
    for lab, c in cases:
        recs = store.of_case(lab, c)
        for kind in ("step_down", "step_up"):
            m = margins(recs, kind)
            if m.trials:
                L.append(f"| {lab} | {NAMES.get(c, c)} | {kind.replace('_', ' ')} [mm] | - | {m.text(1e3)} | "
                         f"{_f(None if m.first_fall is None else 1e3 * m.first_fall, '.0f')} | {m.first_fall_mode or '-'} | {m.trials} |")
        for kind in ("push_forward", "push_backward"):
            for ph in sorted({r["phase"] for r in recs if r["kind"] == kind}):
                m = margins(recs, kind, ph)
                L.append(f"| {lab} | {NAMES.get(c, c)} | {kind.replace('_', ' ')} [N s] | {ph:g} | {m.text()} | "
                         f"{_f(m.first_fall)} | {m.first_fall_mode or '-'} | {m.trials} |")
    return L


def _model_errors_section(store: TrialStore, cases) -> list[str]:
    L = ["", "### Model errors", "", "| case | controller | error | value | outcome |", "|---|---|---|---|---|"]
    for lab, c in cases:
        for r in sorted((r for r in store.of_case(lab, c) if r["kind"] in MODEL_ERRORS), key=lambda r: (r["kind"], r["magnitude"])):
            unit = UNITS[r["kind"]]
            value = f"{r['magnitude']:+.0%}" if r["kind"] == "torso_mass" else f"{r['magnitude']:g}" + ("" if unit == "-" else f" {unit}")
            outcome = "walked" if r["survived"] else f"fell ({r['fall_mode']}) in half step {r['fall_step']}"
            L.append(f"| {lab} | {NAMES.get(c, c)} | {r['kind'].replace('_', ' ')} | {value} | {outcome} |")
    return L


def _energy_section(store: TrialStore, cases) -> list[str]:
    L = ["", "### The energy of balancing", "",
         ("Energy per half step [J] of all motors (eqs. 12-13 at every simulation step) and of the wheel motor, on the "
          "undisturbed trials (step of 0 mm: the settled walk, 10 more half steps)."), "",
         "| case | controller | energy per half step [J] | wheel motor [J] |", "|---|---|---|---|"]
    for lab, c in cases:
        rows = [r for r in store.of_case(lab, c) if r["kind"] in ("step_down", "step_up") and r["magnitude"] == 0.0 and r["survived"]]
        if rows:
            L.append(f"| {lab} | {NAMES.get(c, c)} | {np.mean([r['energy_per_step'] for r in rows]):.2f} | "
                     f"{np.mean([r['wheel_energy_per_step'] for r in rows]):.2f} |")
    return L


def _floquet_section(out: Path) -> list[str]:
    fpath = out / "floquet.json"
    if not fpath.exists():
        return []
    fl = json.loads(fpath.read_text())
    L = ["", "### Floquet multipliers of the stride map", "",
         ("Fixed point by Newton on the stride map (chord method, the Jacobian of the settled state) from the section "
          "state after 8 strides; Jacobian at the best Newton iterate by central differences with steps h (1e-3 rad, "
          "1e-2 rad/s, 1e-3 for the controller states) and h/4; spread = largest distance between the two sets' matched "
          "multipliers. The residual is |P(x) - x| (inf-norm) at the best Newton iterate: the target 1e-8 is not reached "
          "where the stride map jumps (see `stability.py`). Where Newton stopped early (in brackets), that iterate is "
          "not a fixed point, and a large spread says the difference quotients are not derivatives."), "",
         "| case | max abs(mu), h | max abs(mu), h/4 | spread | Newton residual | multipliers (h, modulus > 0.05) |",
         "|---|---|---|---|---|---|"]
    for key, f in fl.items():
        label, _, controller = key.partition(" | ")
        key = f"{label}, {NAMES.get(controller, controller)}"
        if "error" in f:
            L.append(f"| {key} | n/a | n/a | n/a | n/a | {f['error']} |")
            continue
        big = _listed(f["multipliers"])
        stop = f" (Newton: {f['newton_stop']})" if f.get("newton_stop") and f["newton_stop"] != "converged" else ""
        L.append(f"| {key} | {f['max_modulus']:.3f} | {f['max_modulus_fine']:.3f} | {f['spread']:.3f} | {f['residual']:.1e}{stop} | {big} |")
    _plot_floquet(fl, out / FLOQUET_FIGURE)
    return L + ["", f"![Floquet multipliers at both step sizes]({FLOQUET_FIGURE})"]


def _floquet_fit_section(out: Path) -> list[str]:
    fpath = out / FIT_FILE
    if not fpath.exists():
        return []
    fl = json.loads(fpath.read_text())
    first = next((f for f in fl.values() if "fits" in f), None)
    if first is None:
        return []
    scales = [g["scale"] for g in first["fits"]]
    L = ["", "### Floquet multipliers from fits of the stride map", "",
         ("The stride map fitted by least squares, P(x0 + d) = c + J d, over random perturbations d uniform in "
          "+-a h (h the steps above; a = " + ", ".join(f"{a:g}" for a in scales) + "; "
          f"{(first['fits'][0]['samples'] + first['fits'][0]['falls']) // max(len(first['coordinates']), 1)} strides per coordinate and amplitude) about the "
          "section state after 8 strides, x0 (`stability.regression_multipliers`). Where P jumps, the jumps are scatter "
          "about the fitted plane, not a quotient of the step. The multipliers are J's eigenvalues; the interval is the bootstrap 95 % "
          "interval of the largest modulus; R^2 is of all coordinates in units of their steps (in brackets the worst "
          "coordinate's: one the section barely moves has a small response and a low R^2 of its own); spread as above, between the two amplitudes; "
          "the residuals |P(x) - x| (inf-norm) are walked at x0 and at the first fit's fixed point x0 + (I - J)^-1 (c - x0)."), "",
         "| case | " + " | ".join(f"max abs(mu), a = {a:g} (95 %)" for a in scales) + " | spread | R^2 per amplitude | residual at x0, at x* | "
         "multipliers (first fit, modulus > 0.05) |",
         "|---|" + "---|" * len(scales) + "---|---|---|---|"]
    for key, f in fl.items():
        label, _, controller = key.partition(" | ")
        name = f"{label}, {NAMES.get(controller, controller)}"
        if "error" in f:
            L.append(f"| {name} | " + "n/a | " * len(scales) + f"n/a | n/a | n/a | {f['error']} |")
            continue
        mods = " | ".join(f"{g['max_modulus']:.3f} ({g['modulus_ci'][0]:.3f}-{g['modulus_ci'][1]:.3f})" for g in f["fits"])
        r2 = ", ".join(f"{g['r2_all']:.3f} ({min(g['r2']):.2f})" for g in f["fits"])
        big = _listed(f["fits"][0]["multipliers"])
        star = f"n/a ({f['fixed_point_stop']})" if math.isnan(f["residual"]) else f"{f['residual']:.1e}"
        falls = sum(g["falls"] for g in f["fits"])
        fell = f" ({falls} perturbed strides fell)" if falls else ""
        L.append(f"| {name} | {mods} | {f['spread']:.3f} | {r2} | {f['residual_x0']:.1e}, {star} | {big}{fell} |")
    return L


def _plot_survival(store: TrialStore, cases, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = survival_figure(store, cases)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def survival_figure(store: TrialStore, cases=None):
    """Survival over rough-terrain sigma (with 95 % intervals) and over step height, one line per case."""
    import matplotlib.pyplot as plt

    cases = _cases(store) if cases is None else cases
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    for lab, c in cases:
        recs = store.of_case(lab, c)
        name = f"{lab.replace('_', ' ')}: {NAMES.get(c, c)}"
        sig = sorted({r["magnitude"] for r in recs if r["kind"] == "rough"})
        if sig:
            sv = [survival(recs, s) for s in sig]
            y = np.array([s.fraction for s in sv])
            err = np.array([[s.fraction - s.ci[0], s.ci[1] - s.fraction] for s in sv]).T
            axes[0].errorbar(1e3 * np.array(sig), y, yerr=err, marker="o", capsize=3, label=name)
        for ax, kind in ((axes[1], "step_down"), (axes[2], "step_up")):
            rows = sorted((r for r in recs if r["kind"] == kind), key=lambda r: r["magnitude"])
            if rows:
                ax.step([1e3 * r["magnitude"] for r in rows], [1.0 if r["survived"] else 0.0 for r in rows], where="mid",
                        marker=".", label=name)
    axes[0].set(xlabel="rough terrain sigma [mm]", ylabel="survival fraction (95 % CI)", ylim=(-0.05, 1.05))
    axes[1].set(xlabel="step down [mm]", ylabel="survived (1) / fell (0)", ylim=(-0.05, 1.05))
    axes[2].set(xlabel="step up [mm]", ylim=(-0.05, 1.05))
    if any(ax.get_legend_handles_labels()[0] for ax in axes):
        axes[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def _plot_floquet(fl: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    t = np.linspace(0, 2 * np.pi, 300)
    ax.plot(np.cos(t), np.sin(t), "k-", lw=0.8)
    for k, (key, f) in enumerate((k, f) for k, f in fl.items() if "error" not in f):
        for field, marker in (("multipliers", "o"), ("multipliers_fine", "x")):
            z = np.array([complex(a, b) for a, b in f[field]])
            ax.plot(z.real, z.imag, marker, color=f"C{k}", mfc="none", ms=6,
                    label=f"{key} ({'h' if field == 'multipliers' else 'h/4'})")
    ax.set_aspect("equal")
    ax.set(xlim=(-1.2, 1.2), ylim=(-1.2, 1.2), xlabel="Re", ylabel="Im", title="Floquet multipliers of the stride map")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=6, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
