"""README.md and docs/*.md describe the software as it is: no run log, and no measured figure typed into prose.

Two rules, each checked on the committed docs and shown to fail on a small synthetic doc. They cover README.md
and docs/*.md; history (CHANGELOG.md, docs/decisions/) is dated by design and is not checked.

**1. No run log.** A commit hash, an ISO date or a clock time dates a text: it says "this was so then", and
reads as stale after the next commit or run. The results files keep the commit and date of their numbers, and
CHANGELOG.md and docs/decisions/ keep the history. What counts (:data:`COMMIT`, :data:`ISO_DATE`,
:data:`CLOCK_TIME`):

* a commit hash: a word of 7 to 40 lowercase hex digits, with at least one digit and one letter (so neither a
  number nor an English word such as "deadbeef" or "facade"), that is not part of a path, key expression, file
  name or longer word (so ``mulebot/robot-3fa85f64c/state`` and ``a1b2c3d4e.json`` are not hashes);
* an ISO date: ``YYYY-MM-DD``, or the basic form with a time, ``YYYYMMDDTHHMM[SS][Z]``;
* a clock time: ``HH:MM`` or ``HH:MM:SS`` standing alone (not in an address such as ``127.0.0.1:8080``).

Placeholders in words (``recordings/demo-<UTC date and time>/``, ``YYYYMMDDTHHMMSSZ``) say what a name holds
without being a date, and pass.

**2. Measured figures only in rendered regions.** A measured number in the docs comes from a results file
through a rendered region (``bench/render.py``; ``tests/test_results_docs.py`` fails when a region differs from
what its file renders). Outside those regions a measured figure is refused, whatever its value. Matching it
against "some number in some results file" would prove nothing: the files hold so many numbers that, rounded
as a doc rounds them (or taken as percentages), they match nearly any whole number or small figure of one or
two decimals, so such a check could not fail. A figure counts as measured by its form (:data:`MARKERS`):

* a ratio: a number written with ``×`` right after it (``3.71×``);
* a count rate: messages, steps, solutions, queries, samples or calls a second, or ``k/s`` (``59 k msg/s``);
* a tally, the form of a success count: ``8/10``, ``4 of 11``, ``1 in 7``;
* a share: ``98 % of`` something;
* a statistic's value: a number right after median, mean, p50, p90, p99, real-time factor, RTF or load
  (average) (``p99 125 ms``, ``load 21``);
* a run's duration: a number after "took" in the same clause (``took 1 min 35 s``);
* a "Measured" lead: every number of a paragraph with a sentence that starts with "Measured", and of the table
  right after it.

Not measurements, so not refused: a bound (a number right after ``≤ ≥ < > ±``, "at most", "at least", "up to"
or "within": the aims, bars and tolerances), a number hyphenated to a word (``2-core``, ``1-minute``: it names
a kind), anything in an inline code span (identifiers, commands, formulas such as ``15/8 / T``), and a fenced
block of a command's output (```` ```text ````, ```` ```json ````): that is one run's output, shown for its form,
and the prose may not quote its figures as results. Specification constants (link lengths, the 4 ms tick,
250 Hz, commanded speeds) have none of these forms.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import pytest

from bench.results import ROOT

DOCS = ["README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md"))]
"""The reference docs: the README and docs/*.md (docs/decisions/ is history, dated by design)."""

COMMIT = re.compile(r"(?<![\w/#.\-])(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}(?![\w/\-]|\.\w)")
ISO_DATE = re.compile(r"(?<!\d)(?:\d{4}-[01]\d-[0-3]\d|\d{4}[01]\d[0-3]\dT[0-2]\d[0-5]\d(?:[0-5]\d)?Z?)(?!\d)")
CLOCK_TIME = re.compile(r"(?<![\w.:/\[\]])(?:[01]?\d|2[0-3]):[0-5]\d(?::[0-5]\d)?(?![\w:/]|\.\d)")
RUN_LOG = {"a commit hash": COMMIT, "an ISO date": ISO_DATE, "a clock time": CLOCK_TIME}

NUMBER = r"(?<![\w.,])[-+−]?\d[\d,]*(?:\.\d+)?(?:e[-+−]?\d+)?(?!-[^\W\d])"
"""A number as the docs write it (``1,500``, ``-0.08``, ``2e-16``), not one hyphenated to a word (``2-core``)."""
COUNTED = r"(?:msg|messages|steps|solutions|queries|samples|calls)"
MARKERS = {
    "a ratio": re.compile(rf"{NUMBER}×"),
    "a count rate": re.compile(rf"{NUMBER}\s*(?:[kM]\s*)?{COUNTED}\s*(?:/s\b|a second|per second)|{NUMBER}\s*[kM]/s\b"),
    "a tally": re.compile(r"(?<![\w./,-])\d+\s*(?:/|\bof\b|\bin\b)\s*\d+(?![\w./,-])"),
    "a share": re.compile(rf"{NUMBER}\s*% of\b"),
    "a statistic's value": re.compile(
        rf"\b(?:median|mean|p50|p90|p99|real-time factor|RTF|load(?: averages?)?)\s+(?:of\s+)?{NUMBER}"
    ),
    "a run's duration": re.compile(rf"\btook\b[^.;:]*?{NUMBER}"),
}
BOUND = re.compile(r"(?:[≤≥<>±]|\bat most|\bat least|\bup to|\bwithin)\s*$")
MEASURED_LEAD = re.compile(r"(?:^|[.!?]\s+|\*\*?|^[*-]\s+)Measured\b")
CODE_SPAN = re.compile(r"`[^`]*`")
OUTPUT_FENCES = {"text", "json"}
BEGIN, END = "<!-- BEGIN results:", "<!-- END results:"


@dataclass(frozen=True)
class Finding:
    """One refused piece of a doc: its line, what it is, and the text."""

    line: int
    what: str
    text: str

    def __str__(self) -> str:
        return f"line {self.line}: {self.what}: {self.text!r}"


def run_log(text: str) -> list[Finding]:
    """Every commit hash, ISO date and clock time in ``text`` (rule 1), wherever it stands."""
    return [
        Finding(number, what, match.group())
        for number, line in enumerate(text.splitlines(), 1)
        for what, pattern in RUN_LOG.items()
        for match in pattern.finditer(line)
    ]


def _prose(text: str) -> list[tuple[int, str] | None]:
    """The lines that rule 2 reads, code spans blanked; None for a line outside them (rendered, output, blank)."""
    out: list[tuple[int, str] | None] = []
    fence: str | None = None
    rendered = False
    for number, line in enumerate(text.splitlines(), 1):
        if line.startswith("```"):
            fence = line[3:].strip() if fence is None else None
            out.append(None)
            continue
        if line.startswith(BEGIN):
            rendered = True
        skipped = rendered or fence in OUTPUT_FENCES or not line.strip()
        if line.startswith(END):
            rendered = False
        out.append(None if skipped else (number, CODE_SPAN.sub(lambda m: " " * len(m.group()), line)))
    return out


def _lead_lines(lines: list[tuple[int, str] | None]) -> set[int]:
    """The lines of each paragraph with a sentence starting "Measured", and of the table right after it."""
    marked: set[int] = set()
    blocks: list[list[tuple[int, str]]] = [[]]
    for entry in lines:
        if entry is None:
            blocks.append([])
        else:
            blocks[-1].append(entry)
    blocks = [b for b in blocks if b]
    for i, block in enumerate(blocks):
        if any(MEASURED_LEAD.search(line) for _, line in block):
            marked |= {n for n, _ in block}
            if i + 1 < len(blocks) and blocks[i + 1][0][1].startswith("|"):
                marked |= {n for n, _ in blocks[i + 1]}
    return marked


def measured_figures(text: str) -> list[Finding]:
    """Every measured figure in ``text`` outside its rendered regions and output blocks (rule 2)."""
    lines = _prose(text)
    lead = _lead_lines(lines)
    found = []
    for entry in lines:
        if entry is None:
            continue
        number, line = entry
        markers = dict(MARKERS)
        if number in lead:
            markers["a number under a 'Measured' lead"] = re.compile(NUMBER)
        for what, pattern in markers.items():
            for match in pattern.finditer(line):
                if not BOUND.search(line[: match.start()]):
                    found.append(Finding(number, what, match.group().strip()))
    return found


@pytest.mark.parametrize("doc", DOCS)
def test_a_doc_holds_no_commit_hash_date_or_clock_time(doc: str) -> None:
    """README.md and docs/*.md name no commit and no date or time: those are the results files' and the history's."""
    findings = run_log((ROOT / doc).read_text("utf-8"))
    assert not findings, f"{doc}: move history to CHANGELOG.md or docs/decisions/:\n" + "\n".join(map(str, findings))


@pytest.mark.parametrize("doc", DOCS)
def test_a_measured_figure_is_only_in_a_rendered_region(doc: str) -> None:
    """Outside the regions rendered from bench/results/, README.md and docs/*.md present no measured figure."""
    findings = measured_figures((ROOT / doc).read_text("utf-8"))
    hint = "render it from a results file (bench/render.py), reword it, or move it to docs/decisions/"
    assert not findings, f"{doc}: {hint}:\n" + "\n".join(map(str, findings))


def test_the_run_log_rule_fails_on_a_dated_run() -> None:
    """A hash, a date and a time are each found; placeholders, key expressions, paths and addresses are not."""
    doc = "On `b47b9ca` (7b7fb7fd70be9413b2abcd24c881b1ec4f4a67df), 2026-12-17 09:51 UTC, demo-20261217T094825Z.\n"
    assert [f.what for f in run_log(doc)] == ["a commit hash"] * 2 + ["an ISO date"] * 2 + ["a clock time"]
    fine = (
        "`recordings/demo-<UTC date and time>/` (`demo-YYYYMMDDTHHMMSSZ`), `mulebot/robot-3fa85f64c/state/base`,\n"
        "a1b2c3d4e.json, deadbeef, 1234567, 2e-16 m, `ws://127.0.0.1:8765`, `tls/[::]:7447`, 10:1, `--cfg a:false`\n"
    )
    assert run_log(fine) == []


DIGIT = "7"
"""The digit the measurement rule's template is filled with."""


def test_the_measurement_rule_fails_on_a_typed_figure() -> None:
    """Typed measurements are found in prose and under a Measured lead, but not in a rendered region or output.
    The doc is a template of the figures' forms with one digit ``d`` put in at run time: only the form matters,
    and no figure here stands for a run."""
    forms = (
        "The stack ran at real-time factor {d}.{d}{d}, {d}.{d}{d}× the bare physics, {d}{d} k msg/s; {d}/{d}{d}"
        " missions passed, {d} of {d}\nfailed, {d}{d} % of ticks late, p99 {d}{d} ms at load {d}{d}; the run took"
        " {d} min {d} s.\n\nMeasured on this machine:\n\n| case | CPU |\n|---|---|\n| idle | {d}.{d} % |\n"
    )
    doc = forms.format(d=DIGIT)
    found = {f.text for f in measured_figures(doc)}
    expected_forms = (
        "real-time factor {d}.{d}{d}", "{d}.{d}{d}×", "{d}{d} k msg/s", "{d}/{d}{d}", "{d} of {d}", "{d}{d} % of",
        "p99 {d}{d}", "load {d}{d}", "{d}.{d}",
    )  # fmt: skip
    assert {form.format(d=DIGIT) for form in expected_forms} <= found
    assert any(text.startswith("took") for text in found)
    figures = f"real-time factor {DIGIT}.{DIGIT}{DIGIT}, {DIGIT}.{DIGIT}{DIGIT}×"
    rendered = f"{BEGIN}x (python -m bench.render; do not edit) -->\n{figures}\n{END}x -->\n"
    output = "```text\n" + f"real-time factor {DIGIT}.{DIGIT}{DIGIT}; {DIGIT}/{DIGIT} kinematics" + "\n```\n"
    assert measured_figures(rendered + output) == []


def test_specification_constants_are_not_measurements() -> None:
    """The tick, rates, commanded speeds, sizes, bounds and formulas in code spans pass the measurement rule."""
    doc = (
        "A tick every 4 ms (250 Hz) at 0.3 m/s for 60 s; a 10 x 7 in body, 0.10 × 0.20 × 0.12 m parcel, 2 × 4 mm;\n"
        "the aim ≤ 1.10×, ≥ 500 k/s, drift < 5 %, within 10 % of the gait's; `15/8 / T`; a 2-core machine, its\n"
        "1-minute load average; ki 0.5/s; one sample, 1,000 times a second; Computed (not measured: `x`).\n"
    )
    assert measured_figures(doc) == []
