"""The console table and the Markdown report of a suite run (a plot per failing case)."""

from __future__ import annotations

from pathlib import Path
from typing import IO

from wmds_service.regress.compare import CaseVerdict, FindingVerdict
from wmds_service.regress.runner import CaseRun

COLUMNS = ("case", "RMS Δax m/s²", "RMS Δay m/s²", "RMS Δψ̈ rad/s²", "max dist m", "hull m²",
           "result")


def _row(v: CaseVerdict) -> list[str]:
    if v.status == "error":
        return [v.name, "", "", "", "", "", f"ERROR: {v.error}"]
    x = v.values
    result = "pass" if v.status == "pass" else f"FAIL: {v.failures[0].message}" + (
        f" (+{len(v.failures) - 1})" if len(v.failures) > 1 else "")
    return [v.name, f"{x['errors.ax.rms']:.3f}", f"{x['errors.ay.rms']:.3f}",
            f"{x['errors.yaw_acc.rms']:.3f}", f"{x['workspace.max_distance_m']:.1f}",
            f"{x['workspace.hull_area_m2']:.0f}", result]


def table(verdicts: list[CaseVerdict]) -> list[list[str]]:
    return [list(COLUMNS), *(_row(v) for v in verdicts)]


def print_table(suite_name: str, verdicts: list[CaseVerdict], findings: list[FindingVerdict],
                *, wall_s: float, report: Path | None, junit: Path | None,
                out: IO[str]) -> None:
    """The per-case table of acceleration error and workspace use with pass/fail, the
    findings, a one-line summary and where the report and JUnit file are."""
    rows = table(verdicts)
    widths = [max(len(r[i]) for r in rows) for i in range(len(COLUMNS) - 1)]
    for j, r in enumerate(rows):
        cells = [c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in
                 enumerate(zip(r[:-1], widths, strict=True))]
        print("  ".join([*cells, r[-1]]), file=out)
        if j == 0:
            print("  ".join(["-" * w for w in widths] + ["------"]), file=out)
    for f in findings:
        print(f"finding {f.id}: {f.label}", file=out)
    n_pass = sum(v.status == "pass" for v in verdicts)
    n_fail = sum(v.status == "fail" for v in verdicts)
    n_err = sum(v.status == "error" for v in verdicts)
    f_ok = sum(f.reproduced for f in findings)
    f_known = sum(not f.reproduced and not f.bad for f in findings)
    line = f"suite {suite_name}: {n_pass} passed, {n_fail} failed, {n_err} did not run"
    if findings:
        line += f"; findings: {f_ok}/{len(findings)} reproduced" + (
            f", {f_known} known not reproduced" if f_known else "")
    print(f"{line} ({wall_s:.1f} s)", file=out)
    if report is not None:
        print(f"report: {report}", file=out)
    if junit is not None:
        print(f"junit: {junit}", file=out)


def _plot(r: CaseRun, v: CaseVerdict, path: Path) -> Path | None:
    """Reference vs perceived ax, ay, yaw acceleration of a case."""
    s = r.signals
    if not s or not s.get("t"):
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(9, 6.5), sharex=True)
    for a, (key, unit) in zip(axes, (("ax", "m/s²"), ("ay", "m/s²"), ("yaw_acc", "rad/s²")),
                              strict=True):
        a.plot(s["t"], s[f"{key}_ref"], label="reference", lw=1.2)
        a.plot(s["t"], s[key], label="perceived (WMDS)", lw=1.0, alpha=0.85)
        a.set_ylabel(f"{key} [{unit}]")
        a.grid(True)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{v.name}: {v.failures[0].message if v.failures else ''}", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def write_report(out_dir: Path, suite_name: str, suite_path: Path, verdicts: list[CaseVerdict],
                 runs: list[CaseRun], findings: list[FindingVerdict], *, baseline: Path | None,
                 rtol: float, mode: str, wall_s: float) -> Path:
    """``report.md`` in ``out_dir`` with the table, each failure and its plot
    (``plots/<case>.png``), the findings and the baseline notes."""
    from wmds_service.outputs import atomic_write

    out_dir.mkdir(parents=True, exist_ok=True)
    rows = table(verdicts)
    n_bad = sum(v.status != "pass" for v in verdicts) + sum(f.bad for f in findings)
    md = [f"# wmds regress: suite `{suite_name}`", "",
          f"Suite file `{suite_path}`; {mode}; baseline "
          f"{f'`{baseline}`' if baseline else 'none'} (rtol {rtol:g}, direction-aware: a "
          f"smaller error is never a regression); {wall_s:.1f} s.", "",
          f"**{'PASS' if n_bad == 0 else 'FAIL'}**: {sum(v.status == 'pass' for v in verdicts)}"
          f"/{len(verdicts)} cases pass" + (f", {sum(f.reproduced for f in findings)}/"
                                             f"{len(findings)} findings reproduced"
                                             if findings else "") + ".", "",
          "| " + " | ".join(rows[0]) + " |", "|" + "---|" * len(rows[0])]
    md += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows[1:]]
    failing = [(v, r) for v, r in zip(verdicts, runs, strict=True) if v.status != "pass"]
    if failing:
        md += ["", "## Failing cases", ""]
    for v, r in failing:
        md += [f"### {v.name}", ""]
        if v.status == "error":
            md += [f"Did not run: `{v.error}`", ""]
            continue
        md += [f"- [{f.kind}] `{f.message}`" for f in v.failures]
        png = _plot(r, v, out_dir / "plots" / f"{v.name.replace('/', '__')}.png")
        if png is not None:
            md += ["", f"![{v.name}]({png.relative_to(out_dir).as_posix()})"]
        md.append("")
    if findings:
        md += ["", "## Findings", ""]
        for f in findings:
            md.append(f"- **{f.id}**: {f.label} — {f.rule}")
            md += [f"  - `{c}`" for c in f.checks]
    notes = [(v.name, n) for v in verdicts for n in v.notes]
    if notes:
        md += ["", "## Notes", ""] + [f"- {name}: {n}" for name, n in notes]
    path = out_dir / "report.md"
    with atomic_write(path) as fh:
        fh.write("\n".join(md) + "\n")
    return path
