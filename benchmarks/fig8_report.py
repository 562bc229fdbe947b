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
           "| optimised under | wheel mass | v* | c_et point mass | c_et RWS | reduction | limbs: touchdown, single support (point mass -> RWS) | wheel: touchdown, single support, regenerated | peak wheel rate / limit (waypoints; the rule's rate) | RWS gait under the other rule: c_et, vs its point mass's |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for rule in RULE_NAMES:
        other = next(r for r in RULE_NAMES if r != rule)
        for mass in sorted({r["mass"] for r in rows}):
            for speed in sorted({r["speed"] for r in rows}):
                pm, rw = by.get((rule, mass, speed, "pm")), by.get((rule, mass, speed, "wheel"))
                if pm is None or rw is None:
                    out.append(f"| {RULE_NAMES[rule]} | {mass:g} kg | {speed:g} | not converged | | | | | | |")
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
                    f"{o_rw:.5f}, {100 * (o_rw / o_pm - 1):+.1f} % |")
    return "\n".join(out)
