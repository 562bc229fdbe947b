from pathlib import Path

docs = Path("/work/wt-robust/docs/reproduction")
head = Path("/work/robust-run/header.md").read_text()
main = (docs / "robustness" / "robustness.md").read_text()
main = main.replace("## Does the wheel make walking more robust?", "## Does the wheel make walking more robust?\n\n(The reduced run on the contact-implicit gaits, issue criteria.)", 1)
main = main.replace("](robustness_", "](robustness/robustness_")
def sub(name, title):
    t = (docs / name / "robustness.md").read_text()
    body = t[t.index("### Random rough terrain"):]
    body = body.replace("### ", "#### ").replace("](robustness_", f"]({name}/robustness_")
    return f"### {title}\n\n" + body
hops = sub("robustness_hops", "Diagnostic: the same trials with stance-foot slip and lift-off not counted as falls (contact-implicit gaits; steps every 4 mm and 10 mm, rough terrain at 5 mm)")
hyb = sub("robustness_hybrid", "The hybrid (physically consistent) gaits: a subset of the trials, issue criteria")
old = Path("/work/robust-run/old_walks.md").read_text()
old_note = ("### Walks measured before issue 18 (commit 5c3142d)\n\nThe walk and energy tables below were measured by the code before "
            "issue 18 (the ground as world geoms, touchdown at the first 2e-4 s step with contact, falls only by hip height, pitch 0.6 rad, "
            "stall and shuffle; the wheel modes 'phase' = feedback on and 'plan' = feedback off) with `ernie-rws simulate --report "
            "docs/reproduction/` (their data: `stability.json`). They were not re-measured here; the Floquet multipliers and the bisection margins of that version "
            "are superseded by the sections above and were removed.\n\n")
old = old.replace("### Walks", "#### Walks", 1)
text = head + "\n" + main.replace("## Does the wheel", "### Does the wheel", 1).replace("\n### ", "\n#### ") + "\n" + hops + "\n" + hyb + "\n" + old_note + old
(docs / "stability.md").write_text(text)
print(len(text))
