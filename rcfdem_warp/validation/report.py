"""Validation reports: measured values against references, with tolerances and pass/fail.

``rcfdem validate CASE`` writes ``report.json`` and ``report.md`` (``Report.write``).
"""

from __future__ import annotations

import json
import math
import os
import platform
from dataclasses import asdict, dataclass, field

from ..io.atomic import atomic_path, write_text


@dataclass
class Check:
    """One measured quantity against its reference: passed when |measured - reference| <= tolerance
    (``kind="abs"``), when measured >= reference (``kind="min"``) or measured <= reference (``kind="max"``)."""

    name: str
    measured: float
    reference: float
    tolerance: float = 0.0
    kind: str = "abs"
    unit: str = ""
    note: str = ""
    passed: bool = field(init=False)

    def __post_init__(self):
        m, r = float(self.measured), float(self.reference)
        if not math.isfinite(m):
            self.passed = False
        elif self.kind == "abs":
            self.passed = abs(m - r) <= self.tolerance
        elif self.kind == "min":
            self.passed = m >= r
        elif self.kind == "max":
            self.passed = m <= r
        else:
            raise ValueError(f"unknown check kind {self.kind!r}")

    @property
    def error(self) -> float:
        return float(self.measured) - float(self.reference)

    def describe_target(self) -> str:
        if self.kind == "min":
            return f">= {self.reference:.6g}"
        if self.kind == "max":
            return f"<= {self.reference:.6g}"
        return f"{self.reference:.6g} ± {self.tolerance:.3g}"


@dataclass
class Table:
    title: str
    headers: list[str]
    rows: list[list]


@dataclass
class Report:
    case: str
    title: str
    device: str
    checks: list[Check] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    parameters: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    wall_time: float = 0.0
    figures: list = field(default_factory=list, repr=False)
    """(file name, draw(figure)) pairs rendered to PNG by ``write`` when matplotlib is installed
    (the ``plot`` extra: ``pip install -e ".[plot]"``)."""

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def check(self, *args, **kwargs) -> Check:
        c = Check(*args, **kwargs)
        self.checks.append(c)
        return c

    def table(self, title: str, headers: list[str], rows: list[list]) -> None:
        self.tables.append(Table(title, headers, rows))

    def figure(self, name: str, draw) -> None:
        """A PNG plot ``name`` drawn by ``draw(fig)`` on a matplotlib figure when the report is written."""
        self.figures.append((name, draw))

    def to_dict(self) -> dict:
        figures, self.figures = self.figures, []
        try:
            d = asdict(self)
        finally:
            self.figures = figures
        d.pop("figures", None)
        d["plots"] = [name for name, _ in figures]
        d["passed"] = self.passed
        d["host"] = platform.node()
        for c, cd in zip(self.checks, d["checks"]):
            cd["error"] = c.error
        return d

    def markdown(self) -> str:
        def cell(x) -> str:  # a '|' inside a cell would end it
            return (f"{x:.6g}" if isinstance(x, float) else str(x)).replace("|", "\\|")

        lines = [f"# Validation: {self.title}", "",
                 f"Case `{self.case}` on `{self.device}`, wall time {self.wall_time:.1f} s: "
                 f"**{'PASS' if self.passed else 'FAIL'}**", ""]
        if self.parameters:
            lines.append("Parameters: " + ", ".join(f"{k} = {v}" for k, v in self.parameters.items()))
            lines.append("")
        lines += ["| check | measured | target | error | result | note |", "|---|---|---|---|---|---|"]
        for c in self.checks:
            lines.append(f"| {cell(c.name)} | {float(c.measured):.6g}{(' ' + c.unit) if c.unit else ''} | "
                         f"{cell(c.describe_target())} | {c.error:+.3g} | {'pass' if c.passed else 'FAIL'} | {cell(c.note)} |")
        for t in self.tables:
            lines += ["", f"### {t.title}", "", "| " + " | ".join(cell(h) for h in t.headers) + " |",
                      "|" + "---|" * len(t.headers)]
            for r in t.rows:
                lines.append("| " + " | ".join(cell(x) for x in r) + " |")
        if self.figures:
            lines += [""] + [f"![{name}]({name})" for name, _ in self.figures]
        if self.notes:
            lines += [""] + [f"- {n}" for n in self.notes]
        return "\n".join(lines) + "\n"

    def write_figures(self, directory: str) -> list[str]:
        """Render the figures to PNG files (none, with a note, when matplotlib is missing)."""
        if not self.figures:
            return []
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ModuleNotFoundError:
            self.notes.append("plots not written: install the plot extra (pip install -e \".[plot]\") for "
                              + ", ".join(name for name, _ in self.figures))
            return []
        out = []
        for name, draw in self.figures:
            fig = plt.figure(figsize=(9, 6))
            draw(fig)
            path = os.path.join(directory, name)
            with atomic_path(path) as tmp:
                fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
            plt.close(fig)
            out.append(path)
        return out

    def write(self, directory: str) -> tuple[str, str]:
        os.makedirs(directory, exist_ok=True)
        self.write_figures(directory)
        pj = os.path.join(directory, "report.json")
        pm = os.path.join(directory, "report.md")
        write_text(pj, json.dumps(self.to_dict(), indent=2, default=float))
        write_text(pm, self.markdown())
        return pj, pm


def observed_orders(hs, errors) -> list[float]:
    """Observed convergence orders between successive refinements."""
    out = []
    for (h0, e0), (h1, e1) in zip(zip(hs, errors), zip(hs[1:], errors[1:])):
        out.append(math.log(e0 / e1) / math.log(h0 / h1) if e0 > 0 and e1 > 0 else float("nan"))
    return out
