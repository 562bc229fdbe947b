"""The Fig. 8 section of docs/reproduction/science.md, from ``benchmarks/science.py fig8``'s JSON."""

from __future__ import annotations

from collections import defaultdict

RULE_NAMES = {"trapezoid": "trapezoid", "backward-euler": "w_i = v_i"}
PHASES = ("touchdown", "single support")


def contributions(row: dict, rule: str) -> dict[str, float]:
    """c_et [-] of a gait under ``rule``, by motor group and phase: ``"limbs touchdown"``, ``"limbs single
    support"``, ``"wheel touchdown"``, ``"wheel single support"``, and the wheel's regenerated part."""
    b = row["breakdown"][rule]
    energy = sum(e for motor in b.values() for term in motor.values() for e in term.values())
    scale = row["c_et_by_rule"][rule] / energy  # 1 / (m g d_s)
    out = defaultdict(float)
    for motor, terms in b.items():
        group = "wheel" if motor == "wheel" else "limbs"
        for term, phases in terms.items():
            for phase, e in phases.items():
                out[f"{group} {phase}"] += scale * e
                if group == "wheel" and term == "negative":
                    out["wheel regenerated"] += scale * e
    return dict(out)


def _group(row: dict, rule: str, group: str) -> float:
    c = contributions(row, rule)
    return c[f"{group} touchdown"] + c[f"{group} single support"]


def _k(x: float) -> str:
    return f"{1e3 * x:+.2f}"


def fig8_section(rows: list[dict]) -> str:
    by = {(r["rule"], r["mass"], r["speed"], "wheel" if "RWS" in r["case"] else "pm"): r for r in rows}
    out = ["## Fig. 8: why the trend runs opposite ways under the two rate rules (issue 20, item 5)", "",
           "The wheel (eta_neg 1) and its equal point mass at three speeds, optimised under each rate rule. The gait's "
           "c_et is split by motor group and phase (`ernie_rws.studies.wheel_energy.energy_breakdown`): the touchdown "
           "interval (the one interval of the largest velocity jump, where the transfer of support happens) and the rest "
           "of the half step (single support). Contributions in 1e-3 of c_et; 'regenerated' is the wheel's negative term "
           "(already inside its phases). Peak rate: the wheel's largest |rate| relative to the torso at the waypoints "
           "(what Table I's 240 rpm bound constrains) as a fraction of the limit, then the largest motor rate of the "
           "rule, as a fraction too.", "",
           "| optimised under | wheel mass | v* | c_et point mass | c_et RWS | reduction | limbs: touchdown, single support (point mass -> RWS) | wheel: touchdown, single support, regenerated | peak wheel rate / limit (waypoints; the rule's rate) | RWS gait under the other rule: c_et, vs its point mass's | other rule - own rule, RWS gait: wheel, limbs |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for rule in RULE_NAMES:
        other = next(r for r in RULE_NAMES if r != rule)
        for mass in sorted({r["mass"] for r in rows}):
            for speed in sorted({r["speed"] for r in rows}):
                pm, rw = by.get((rule, mass, speed, "pm")), by.get((rule, mass, speed, "wheel"))
                if pm is None or rw is None:
                    out.append(f"| {RULE_NAMES[rule]} | {mass:g} kg | {speed:g} | not converged | | | | | | | |")
                    continue
                cp, cw = contributions(pm, rule), contributions(rw, rule)
                red = 100 * (pm["c_et"] - rw["c_et"]) / pm["c_et"]
                peak = rw["wheel_rate_peak"]
                o_rw, o_pm = rw["c_et_by_rule"][other], pm["c_et_by_rule"][other]
                out.append(
                    f"| {RULE_NAMES[rule]} | {mass:g} kg | {speed:g} | {pm['c_et']:.5f} | {rw['c_et']:.5f} | {red:+.1f} % | "
                    f"{_k(cp['limbs touchdown'])} -> {_k(cw['limbs touchdown'])}, {_k(cp['limbs single support'])} -> "
                    f"{_k(cw['limbs single support'])} | {_k(cw['wheel touchdown'])}, {_k(cw['wheel single support'])}, "
                    f"{_k(cw['wheel regenerated'])} | {peak['fraction']:.3f}; {peak[rule] / peak['limit']:.3f} | "
                    f"{o_rw:.5f}, {100 * (o_rw / o_pm - 1):+.1f} % | {_k(_group(rw, other, 'wheel') - _group(rw, rule, 'wheel'))}, "
                    f"{_k(_group(rw, other, 'limbs') - _group(rw, rule, 'limbs'))} |")
    return "\n".join(out) + "\n\n" + _summary(by)


def _span(values: list[float], fmt: str = "{:+.1f}") -> str:
    lo, hi = min(values), max(values)
    return fmt.format(lo) if f"{lo:.3g}" == f"{hi:.3g}" else f"{fmt.format(lo)} to {fmt.format(hi)}"


def _summary(by: dict) -> str:
    """What the table shows, every number from it."""
    def rows(rule, mass, kind):
        return [r for (ru, m, _, k), r in by.items() if ru == rule and m == mass and k == kind]

    def reductions(rule, mass):
        pairs = [(by[(rule, mass, v, "pm")], by[(rule, mass, v, "wheel")]) for (ru, m, v, k) in by
                 if ru == rule and m == mass and k == "wheel" and (rule, mass, v, "pm") in by]
        return [100 * (pm["c_et"] - rw["c_et"]) / pm["c_et"] for pm, rw in pairs]

    def gap(row, rule):  # other rule - own rule, in 1e-3 of c_et
        other = next(r for r in RULE_NAMES if r != rule)
        return 1e3 * (row["c_et_by_rule"][other] - row["c_et_by_rule"][rule])

    masses = sorted({m for (_, m, _, _) in by})
    light, heavy = masses[0], masses[-1]
    t, b = "trapezoid", "backward-euler"
    def gaps(rule, mass, kind):
        return _span([gap(r, rule) for r in rows(rule, mass, kind)], "{:+.1f}")

    wheel_td = [contributions(r, t)["wheel touchdown"] * 1e3 for r in rows(t, light, "wheel")]
    peak = {rule: [r["wheel_rate_peak"]["fraction"] for r in rows(rule, light, "wheel")] for rule in RULE_NAMES}
    regen = {m: [-1e3 * contributions(r, t)["wheel regenerated"] for r in rows(t, m, "wheel")] for m in masses}
    gap_lines = "; ".join(f"{RULE_NAMES[rule]}-optimised {m:g} kg: point mass {gaps(rule, m, 'pm')}, wheel {gaps(rule, m, 'wheel')}"
                          for rule in RULE_NAMES for m in masses)
    def damping(rule, mass):
        return _span([1e3 * r["wheel_rule_gap"]["inertia"] / r["weight_distance"] for r in rows(rule, mass, "wheel")], "{:.1f}")

    exact = max(abs(g["gap"] / (g["inertia"] + g["torso"]) - 1) for r in by.values() if (g := r.get("wheel_rule_gap")))
    regen_b = {m: [-1e3 * contributions(r, b)["wheel regenerated"] for r in rows(b, m, "wheel")] for m in masses}
    return "\n".join([
        "What the table shows:", "",
        f"- The trend: under the trapezoid rule the {light:g} kg wheel saves {_span(reductions(t, light))} %, the {heavy:g} kg "
        f"wheel {_span(reductions(t, heavy))} %; under w_i = v_i {_span(reductions(b, light))} % and {_span(reductions(b, heavy))} %.",
        "- The rules' mechanical powers differ by u (v_i - v_{i-1}) / 2 per motor and interval: the trapezoid charges the mean of two rates, "
        "the backward-Euler dynamics move the joint at v_i. Each gait's c_et under the other rule minus its own, in 1e-3: "
        f"{gap_lines}. The trapezoid-optimised {light:g} kg gaits are where the two accountings part most, the wheel's most "
        "of all (in the wheel and in the limbs: last column of the table).",
        f"- The {light:g} kg wheel (a tenth of the {heavy:g} kg wheel's inertia) runs at {_span(peak[t], '{:.2f}')} of its rate "
        f"limit when optimised under the trapezoid rule and at {_span(peak[b], '{:.2f}')} under w_i = v_i. Under the trapezoid "
        f"rule its motor regenerates {_span(regen[light], '{:.1f}')}e-3 of c_et per half step ({heavy:g} kg: "
        f"{_span(regen[heavy], '{:.1f}')}e-3) and spends about as much, a large exchange the trapezoid rule books at the mean "
        f"of two rates; its touchdown interval has no consistent sign ({_span(wheel_td, '{:+.1f}')}e-3).",
        "- Why, for the wheel: its mass sits on the hip axis, so backward Euler gives I (omega_i - omega_{i-1}) = h u_i "
        "(I = m_w r^2, omega its absolute rate). Over a half step the trapezoid rule then books the wheel motor's work as "
        "-h sum u_i (p_{i-1} + p_i) / 2 (p the torso's pitch rate), whatever I is; w_i = v_i books h^2 sum u_i^2 / (2 I) "
        "more, the backward-Euler damping of the wheel's spin, less a torso term "
        f"(`ernie_rws.studies.wheel_energy.wheel_rule_gap`; on the wheel gaits of this table the two sides agree to {exact:.0e}). "
        "So under the trapezoid rule a light wheel costs no more per unit of torque than a heavy one until its rate bound "
        "binds (the radius table below). Under w_i = v_i it pays "
        "the damping, which grows as 1 / I. That term, in 1e-3 of c_et: "
        f"{light:g} kg wheel {damping(t, light)} (trapezoid-optimised) and {damping(b, light)} (w_i = v_i-optimised); "
        f"{heavy:g} kg {damping(t, heavy)} and {damping(b, heavy)}.",
        f"- So under the trapezoid rule the {light:g} kg wheel runs into its 240 rpm bound and saves most. Under "
        f"w_i = v_i it avoids the damping by using the wheel less: it regenerates {_span(regen_b[light], '{:.1f}')}e-3 of "
        f"c_et against {_span(regen[light], '{:.1f}')}e-3 under the trapezoid rule. It saves least, and the saving grows "
        "with the wheel's mass. The paper's account of Fig. 8 (a light wheel saturates) describes the trapezoid optima "
        "here, not those of w_i = v_i.",
    ])
