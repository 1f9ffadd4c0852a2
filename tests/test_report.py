"""Validation reports: the Markdown stays a table whatever the cells hold."""

from rcfdem_warp.validation.report import Report


def test_a_bar_inside_a_cell_does_not_break_the_table():
    r = Report(case="x", title="t", device="cpu")
    r.check("max |v - v_Ghia|", 0.1, 0.0, tolerance=1.0, note="a|b")
    r.table("errors", ["n", "max |u - u_exact|"], [[16, 1e-3]])
    rows = [line for line in r.markdown().splitlines() if line.startswith("|")]
    # every row of a table has as many unescaped separators as its header
    count = [line.replace("\\|", "").count("|") for line in rows]
    assert count[:3] == [7, 7, 7] and count[3:] == [3, 3, 3]
