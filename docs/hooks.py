"""The site's generated parts: mkdocs hooks, and the generators of their committed data.

mkdocs runs these hooks for every page (``hooks:`` in ``mkdocs.yml``):
:func:`on_page_content` shows the docstrings' Sphinx roles (``:class:`X```) as plain code,
and :func:`on_page_markdown` replaces the markers

- ``<!-- generated: cli-reference -->`` by the reference of every ``semiflex`` subcommand,
  read from the argparse parser (``semiflex_pin.cli.build_parser``);
- ``<!-- generated: api PACKAGE -->`` by a mkdocstrings directive for each public module
  of the package (a module added or split shows up by itself; the internal machinery of
  :data:`INTERNAL_PACKAGES` stays out);
- ``<!-- generated: examples -->`` by the source of every ``examples/*.py``;
- ``<!-- generated: bench -->`` by the tables of ``docs/data/bench.json``, the output of
  ``semiflex bench --json`` with the machine, the date and the versions it ran with.

The errata page is committed whole (readable on GitHub too): the part between
``<!-- errata:begin -->`` and ``<!-- errata:end -->`` is the table of
the paper's equation audit (``semiflex verify-paper``, ``semiflex_pin.paper.audit.run_audit``).
Regenerate the data::

    python docs/hooks.py bench      # runs `semiflex bench --json` (about a minute)
    python docs/hooks.py errata     # runs the audit (`semiflex verify-paper`)

``tests/test_docs.py`` checks that the errata page is up to date and that the bench data
holds every figure the benchmark measures today.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from semiflex_pin.paper.audit import AuditEntry

DOCS = Path(__file__).resolve().parent
REPO = DOCS.parent
BENCH_DATA = DOCS / "data" / "bench.json"
ERRATA_PAGE = DOCS / "errata.md"
CLI_MARKER = "<!-- generated: cli-reference -->"
BENCH_MARKER = "<!-- generated: bench -->"
EXAMPLES_MARKER = "<!-- generated: examples -->"
#: ``<!-- generated: api semiflex_pin.x -->``: a ``:::`` directive per public module of x.
API_MARKER = re.compile(r"<!-- generated: api ([\w.]+) -->")
ERRATA_BEGIN = "<!-- errata:begin -->"
ERRATA_END = "<!-- errata:end -->"
#: Width of the argparse help in the CLI reference [characters].
HELP_WIDTH = 96


# ---------------------------------------------------------------------- the CLI reference
def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The subcommands of ``parser``, name → parser, in the order they were added."""
    for action in parser._actions:  # argparse keeps its subparsers only here
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def cli_reference() -> str:
    """Markdown reference of every ``semiflex`` subcommand, from ``build_parser()``."""
    from semiflex_pin.cli import build_parser

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(HELP_WIDTH)  # argparse wraps at the terminal's width
    try:
        parser = build_parser()
        commands = subcommands(parser)
        lines = ["| command | what it does |", "|---|---|"]
        for name, sub in commands.items():
            summary = (sub.description or "").strip().replace("|", "\\|")
            lines.append(f"| [`semiflex {name}`](#semiflex-{name}) | {summary} |")
        lines += ["", "```text", parser.format_help().rstrip(), "```", ""]
        for name, sub in commands.items():
            lines += [f"## semiflex {name}", "", "```text", sub.format_help().rstrip(), "```", ""]
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old
    return "\n".join(lines)


# ---------------------------------------------------------------------- performance
def machine_stamp() -> dict[str, Any]:
    """Where and when a benchmark runs: date, machine, load, versions, commit."""
    import semiflex_pin

    cpu = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        names = re.findall(r"^model name\s*:\s*(.+)$", cpuinfo.read_text(), re.M)
        cpu = names[0].strip() if names else cpu
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True
        ).stdout.strip()
    except OSError:
        commit = ""
    return {
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "system": platform.platform(),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "semiflex_pin": semiflex_pin.__version__,
        "commit": commit or "unknown",
    }


def write_bench_data(path: Path = BENCH_DATA, extra: list[str] | None = None) -> dict:
    """Run ``semiflex bench --json`` and write its result, stamped, to ``path``."""
    before = machine_stamp()
    command = [sys.executable, "-m", "semiflex_pin.cli", "bench", "--json", *(extra or [])]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"semiflex bench failed:\n{done.stderr}")
    result = json.loads(done.stdout)
    stamp = dict(before, load_average_after=[round(x, 2) for x in os.getloadavg()])
    data = {"stamp": stamp, **result}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    return data


def figure_key(name: str) -> str:
    """A figure's name without its counts (they scale with ``--size``)."""
    return re.sub(r"\d[\d,]*", "N", name)


def bench_tables(data: dict) -> str:
    """Markdown of a stamped benchmark result: the stamp, the figures, their notes."""
    from semiflex_pin.bench import TABLE_COLUMNS, figure_cells

    s, m = data["stamp"], data["machine"]
    load = ", ".join(f"{x:g}" for x in s["load_average"])
    after = ", ".join(f"{x:g}" for x in s.get("load_average_after", []))
    lines = [
        f"Measured on {s['date']} by `semiflex bench --json` (N = {m['size']:,}, median of "
        f"{m['repeats']} repeats after a warm-up, "
        f"{'one thread' if m['single_threaded'] else 'BLAS threads not limited'}).",
        "",
        f"- **machine**: {s['cpu']}, {s['cores']} cores ({s['system']})",
        f"- **load average** (1, 5, 15 min): before {load}" + (f"; after {after}" if after else ""),
        f"- **versions**: semiflex_pin {s['semiflex_pin']} (commit {s['commit']}), Python "
        f"{m['python']}, numpy {m['numpy']}, Pinocchio {m['pinocchio']}",
        "",
        "| " + " | ".join(TABLE_COLUMNS) + " |",
        "|" + "---|" * len(TABLE_COLUMNS),
    ]
    verdicts: dict[bool | None, str] = {True: "meets", False: "**misses**", None: "–"}
    for f in data["figures"]:
        lines.append("| " + " | ".join(figure_cells(f, verdicts)) + " |")
    lines += ["", "How each was measured:", ""]
    lines += [f"- **{f['name']}**: {f['note']}" for f in data["figures"] if f["note"]]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------- errata
def errata_table(entries: list[AuditEntry]) -> str:
    """The generated part of the errata page, from the audit's entries (``run_audit()``)."""
    from semiflex_pin.paper.audit import errata_markdown

    wrong = [e for e in entries if not e.matches]
    right = {e.equation for e in entries if e.matches} - {e.equation for e in wrong}
    right = sorted(right, key=lambda eq: (len(eq), eq))
    return (
        f"Of {len(entries)} entries, {len(wrong)} do not match.\n\n"
        f"{errata_markdown(entries)}\n\n"
        f"What checks out: eq {', '.join(right)}.\n"
    )


def errata_page(page: str, entries: list[AuditEntry]) -> str:
    """``page`` with its generated part replaced by the table of the audit's ``entries``."""
    head, rest = page.split(ERRATA_BEGIN, 1)
    _, tail = rest.split(ERRATA_END, 1)
    return f"{head}{ERRATA_BEGIN}\n{errata_table(entries)}{ERRATA_END}{tail}"


# ---------------------------------------------------------------------- examples
def examples_gallery() -> str:
    """Markdown of every ``examples/*.py``: its name, its docstring and its source."""
    import ast

    parts = []
    for path in sorted((REPO / "examples").glob("*.py")):
        source = path.read_text()
        doc = ast.get_docstring(ast.parse(source)) or ""
        parts += [f"## {path.name}", "", doc, "", "```python", source.rstrip(), "```", ""]
    return "\n".join(parts)


# ---------------------------------------------------------------------- API pages
#: Packages of internal machinery: importable and documented in the source, but not part of
#: the API a user calls, so without API pages (the compiled chains behind the linearised
#: FK and the batches: ``ChainProgram``, ``Work``, the planar and spatial kernels).
INTERNAL_PACKAGES = ("semiflex_pin.core.chain",)


def is_internal(module: str) -> bool:
    """Whether ``module`` is, or is inside, one of :data:`INTERNAL_PACKAGES`."""
    return any(module == p or module.startswith(f"{p}.") for p in INTERNAL_PACKAGES)


def api_modules(package: str) -> list[str]:
    """The public modules of ``package``, subpackages' included, in alphabetical order.

    A subpackage comes before its modules; ``_private`` modules and the
    :data:`INTERNAL_PACKAGES` are left out.
    """
    import importlib
    import pkgutil

    paths = importlib.import_module(package).__path__
    names = [info.name for info in pkgutil.walk_packages(paths, f"{package}.")]
    return sorted(
        n for n in names if not any(p.startswith("_") for p in n.split(".")) and not is_internal(n)
    )


def api_directives(package: str) -> str:
    """A mkdocstrings ``:::`` directive for each public module of ``package``."""
    return "\n\n".join(f"::: {name}" for name in api_modules(package)) + "\n"


# ---------------------------------------------------------------------- mkdocs
#: A Sphinx role in a docstring as mkdocstrings renders it: ``:class:<code>~a.b.C</code>``.
SPHINX_ROLE = re.compile(r":(?:class|meth|func|attr|mod|data|exc|obj):<code>(~?)([^<]+)</code>")


def plain_roles(html: str) -> str:
    """``:class:`~a.b.C``` of the docstrings as the code ``C`` (``a.b.C`` without the ``~``)."""
    return SPHINX_ROLE.sub(
        lambda m: f"<code>{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}</code>",
        html,
    )


def on_page_content(html: str, page: Any, config: Any, files: Any) -> str:
    """Show the docstrings' Sphinx roles as plain code (mkdocs hook)."""
    return plain_roles(html)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Fill in the generated parts of a page (mkdocs hook)."""
    if CLI_MARKER in markdown:
        markdown = markdown.replace(CLI_MARKER, cli_reference())
    markdown = API_MARKER.sub(lambda m: api_directives(m.group(1)), markdown)
    if EXAMPLES_MARKER in markdown:
        markdown = markdown.replace(EXAMPLES_MARKER, examples_gallery())
    if BENCH_MARKER in markdown:
        markdown = markdown.replace(BENCH_MARKER, bench_tables(json.loads(BENCH_DATA.read_text())))
    return markdown


def main(argv: list[str] | None = None) -> int:
    """``python docs/hooks.py bench [ARGS of semiflex bench] | errata``."""
    parser = argparse.ArgumentParser(prog="python docs/hooks.py", description=main.__doc__)
    parser.add_argument("what", choices=("bench", "errata"))
    args, extra = parser.parse_known_args(argv)
    if args.what == "bench":
        write_bench_data(extra=extra)
        print(f"wrote {BENCH_DATA.relative_to(REPO)}")
    else:
        from semiflex_pin.paper.audit import run_audit

        ERRATA_PAGE.write_text(errata_page(ERRATA_PAGE.read_text(), run_audit()))
        print(f"wrote {ERRATA_PAGE.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
