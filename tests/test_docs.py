"""The documentation: every code block of the site and the README runs, the site builds.

The blocks follow the convention of ``docs/contributing.md`` ("Documentation"):

- ```python blocks of one page run in order in one namespace (cwd: a temporary folder);
  a ```text block right after one (only blank lines between) is its exact stdout;
- ```console blocks: ``$ `` lines are shell commands (the environment's ``bin`` first on
  PATH), the lines after each its exact stdout; a command must exit with 0;
- ```json blocks must parse; other ```text blocks are shown, not run;
- ``<!-- skip: reason -->`` on the line before a fence skips that block (a skipped test
  here, listed with its reason by ``pytest -ra``).

Any other language is an error: a block either runs or says why not.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from helpers import REPO, load_script, public_methods

PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
SKIP = re.compile(r"^<!-- skip: (.*\S) -->$")
FENCE = re.compile(r"^```(\S*)\s*$")
LANGUAGES = {"python", "text", "console", "json"}


@dataclass(frozen=True)
class Block:
    """One fenced code block of a page."""

    page: str
    line: int  # 1-based line of the opening fence
    language: str
    code: str
    skip: str | None = None  # the reason, when skipped
    output: str | None = None  # a python block: the text block after it

    @property
    def where(self) -> str:
        return f"{self.page}:{self.line}"


def parse_blocks(text: str, page: str = "page") -> list[Block]:
    """The fenced blocks of a Markdown text, each python block paired with its output."""
    lines = text.splitlines()
    raw: list[tuple[int, str, str, str | None, int]] = []  # line, lang, code, skip, end
    i = 0
    while i < len(lines):
        match = FENCE.match(lines[i])
        if not match:
            i += 1
            continue
        start, language = i, match.group(1)
        skip = SKIP.match(lines[i - 1]) if i else None
        i += 1
        body = []
        while i < len(lines) and lines[i].rstrip() != "```":
            body.append(lines[i])
            i += 1
        if i == len(lines):
            raise ValueError(f"{page}:{start + 1}: unclosed code block")
        code = "\n".join(body) + "\n"
        raw.append((start + 1, language, code, skip.group(1) if skip else None, i + 1))
        i += 1
    blocks: list[Block] = []
    k = 0
    while k < len(raw):
        line, language, code, skip, end = raw[k]
        output = None
        if language == "python" and k + 1 < len(raw) and raw[k + 1][1] == "text":
            between = lines[end : raw[k + 1][0] - 1]
            if all(not row.strip() for row in between):
                output = raw[k + 1][2]
                k += 1
        blocks.append(Block(page, line, language, code, skip, output))
        k += 1
    return blocks


def page_name(path: Path) -> str:
    return str(path.relative_to(REPO))


BLOCKS = {page_name(p): parse_blocks(p.read_text(), page_name(p)) for p in PAGES}
SKIPPED = [b for blocks in BLOCKS.values() for b in blocks if b.skip]


def run_python(block: Block, namespace: dict) -> str:
    out = io.StringIO()
    code = compile(block.code, f"{block.where} (python block)", "exec", dont_inherit=True)
    with contextlib.redirect_stdout(out):
        exec(code, namespace)
    return out.getvalue()


def console_commands(block: Block) -> list[tuple[str, str]]:
    """The ``$ `` commands of a console block, each with its expected stdout."""
    commands: list[tuple[str, list[str]]] = []
    for row in block.code.splitlines():
        if row.startswith("$ "):
            commands.append((row[2:], []))
        elif commands:
            commands[-1][1].append(row)
        elif row.strip():
            raise AssertionError(f"{block.where}: output before the first '$ ' command")
    return [(cmd, "\n".join(out)) for cmd, out in commands]


def shell_env() -> dict[str, str]:
    bin_dir = str(Path(sys.executable).parent)
    return dict(
        os.environ, PATH=bin_dir + os.pathsep + os.environ.get("PATH", ""), MPLBACKEND="Agg"
    )


def same(shown: str, printed: str) -> bool:
    return shown.rstrip("\n") == printed.rstrip("\n")


def run_page(blocks: list[Block], folder: Path) -> int:
    """Run a page's blocks in ``folder``; the number run."""
    namespace: dict = {"__name__": "__docs__"}
    ran = 0
    old = Path.cwd()
    os.chdir(folder)
    try:
        for block in blocks:
            if block.skip:
                continue
            if block.language == "python":
                printed = run_python(block, namespace)
                if block.output is not None and not same(block.output, printed):
                    raise AssertionError(
                        f"{block.where}: the block printed\n{printed}\ninstead of\n{block.output}"
                    )
            elif block.language == "console":
                for command, shown in console_commands(block):
                    done = subprocess.run(
                        command,
                        shell=True,
                        cwd=folder,
                        env=shell_env(),
                        capture_output=True,
                        text=True,
                        timeout=300,
                    )
                    if done.returncode:
                        raise AssertionError(
                            f"{block.where}: `{command}` exited with {done.returncode}:\n"
                            f"{done.stderr}"
                        )
                    if not same(shown, done.stdout):
                        raise AssertionError(
                            f"{block.where}: `{command}` printed\n{done.stdout}"
                            f"\ninstead of\n{shown}"
                        )
            elif block.language == "json":
                json.loads(block.code)
            else:
                continue  # a text block: shown, not run
            ran += 1
    finally:
        os.chdir(old)
    return ran


# ---------------------------------------------------------------------- the collector
def test_the_collector_pairs_blocks_with_their_output():
    text = (
        "# t\n\n```python\nprint(1)\n```\n\n```text\n1\n```\n\nprose\n\n"
        "<!-- skip: serves forever -->\n```console\n$ semiflex view\n```\n\n"
        "```text\nshown only\n```\n\n```python\nx = 2\n```\nprose\n```text\nnot output\n```\n"
    )
    blocks = parse_blocks(text)
    assert [(b.line, b.language, b.output, b.skip) for b in blocks] == [
        (3, "python", "1\n", None),
        (14, "console", None, "serves forever"),
        (18, "text", None, None),
        (22, "python", None, None),
        (26, "text", None, None),
    ]


def test_the_collector_compares_output(tmp_path):
    good = parse_blocks("```python\nprint(6 * 7)\n```\n```text\n42\n```\n")
    assert run_page(good, tmp_path) == 1
    bad = parse_blocks("```python\nprint(6 * 7)\n```\n```text\n43\n```\n")
    with pytest.raises(AssertionError, match="printed\n42\n\ninstead of\n43"):
        run_page(bad, tmp_path)
    console = parse_blocks("```console\n$ echo hi\nho\n```\n")
    with pytest.raises(AssertionError, match="`echo hi` printed\nhi\n\ninstead of\nho"):
        run_page(console, tmp_path)
    failing = parse_blocks("```console\n$ false\n```\n")
    with pytest.raises(AssertionError, match="`false` exited with 1"):
        run_page(failing, tmp_path)


def test_every_block_is_of_a_known_language():
    unknown = [
        f"{b.where}: ```{b.language}"
        for blocks in BLOCKS.values()
        for b in blocks
        if b.language not in LANGUAGES and not b.skip
    ]
    assert not unknown, "blocks that neither run nor say why not (<!-- skip: reason -->):\n" + (
        "\n".join(unknown)
    )


RUNNABLE = [
    page
    for page, blocks in BLOCKS.items()
    if any(b.language in ("python", "console", "json") and not b.skip for b in blocks)
]


def test_the_pages_have_blocks_to_run():
    assert {"README.md", "docs/index.md", "docs/concepts.md", "docs/ik.md"} <= set(RUNNABLE)


@pytest.mark.parametrize("page", RUNNABLE)
def test_page_blocks_run(page, tmp_path):
    # a page may declare a section type (contributing.md): registered for this page only
    from semiflex_pin.deflection.sections import SECTION_FORMS

    registered = dict(SECTION_FORMS)
    try:
        assert run_page(BLOCKS[page], tmp_path) > 0
    finally:
        SECTION_FORMS.clear()
        SECTION_FORMS.update(registered)


@pytest.mark.parametrize("block", SKIPPED, ids=[b.where for b in SKIPPED])
def test_skipped_block(block):
    assert block.skip.strip()
    pytest.skip(f"{block.where}: {block.skip}")


# ---------------------------------------------------------------------- the site
#: The site's mkdocs hooks and generators (docs/hooks.py).
HOOKS = load_script(REPO / "docs" / "hooks.py")


def test_the_site_builds_strictly_and_offline(tmp_path):
    site = tmp_path / "site"
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "WARNING" not in done.stderr, done.stderr
    pages = sorted(site.rglob("*.html"))
    assert len(pages) > 10
    html = "\n".join(p.read_text() for p in pages)
    assert "fonts.googleapis.com" not in html and "fonts.gstatic.com" not in html
    loaded = re.findall(r'(?:<script[^>]*src|<link[^>]*href|<img[^>]*src)="(https?://[^"]+)"', html)
    assert not loaded, f"the site loads from the network: {sorted(set(loaded))}"
    assert ":class:<code>" not in html and ":func:<code>" not in html  # the roles made plain
    cli = (site / "cli" / "index.html").read_text()
    assert "semiflex fk" in cli and "usage: semiflex reproduce" in cli
    arm_page = (site / "api" / "arm" / "index.html").read_text()
    assert "semiflex_pin.arm.FlexibleArm" in arm_page
    # every method a user calls, the inherited ones included (tests/test_arm.py checks
    # that each docstring documents its arguments and result), and the index maps
    import semiflex_pin as sf

    methods = [name for name, _ in public_methods(sf.FlexibleArm)]
    assert {"from_urdf", "forward_kinematics", "deflection", "tip_position"} <= set(methods)
    assert {"configuration", "save_urdf", "embed", "split", "dynamics_model"} <= set(methods)
    shown = [*methods, "joint_indices", "deflection_indices"]
    missing = [m for m in shown if f'id="semiflex_pin.arm.FlexibleArm.{m}"' not in arm_page]
    assert not missing, f"FlexibleArm members without an entry on its API page: {missing}"
    assert "of this arm</p>" not in arm_page
    api = "\n".join(p.read_text() for p in (site / "api").rglob("*.html"))
    # the compiled chains are internal: no page
    assert 'id="semiflex_pin.core.chain' not in api and "ChainProgram" not in api
    modules = HOOKS.api_modules("semiflex_pin")
    public = [m for m in modules if not m.startswith("semiflex_pin.cli")]
    assert len(public) > 30
    missing = [m for m in public if f'id="{m}"' not in api]
    assert not missing, f"modules without an API page (docs/api/*.md): {missing}"


def test_the_nav_names_every_page_apart():
    # one "Dynamics" guide and one dynamics API entry, told apart by their titles
    import yaml

    def entries(items):
        for item in items:
            if isinstance(item, str):
                continue
            ((title, target),) = item.items()
            if isinstance(target, list):
                yield from entries(target)
            else:
                yield title, target

    pages = list(entries(yaml.safe_load((REPO / "mkdocs.yml").read_text())["nav"]))
    titles = [title.lower() for title, _ in pages]
    assert len(set(titles)) == len(titles), sorted(titles)
    nav = dict(pages)
    assert [t for t in nav if "dynamics" in t.lower()] == [
        "Dynamics: vibration and simulation",
        "Dynamics API: semiflex_pin.dynamics",
    ]
    assert nav["Dynamics: vibration and simulation"] == "dynamics.md"
    assert nav["Dynamics API: semiflex_pin.dynamics"] == "api/dynamics.md"


def test_the_cli_reference_covers_every_subcommand():
    from semiflex_pin.cli import build_parser
    from semiflex_pin.cli.parser import COMMANDS

    text = HOOKS.cli_reference()
    names = [name for name, _, _ in COMMANDS]
    assert list(HOOKS.subcommands(build_parser())) == names
    assert {"fk", "extend", "verify-paper", "reproduce", "view", "compensate", "map"} <= set(names)
    for name in names:
        assert f"## semiflex {name}\n" in text
        assert f"usage: semiflex {name}" in text
    assert HOOKS.CLI_MARKER in (REPO / "docs" / "cli.md").read_text()


def test_the_errata_page_is_up_to_date(audit_entries):
    page = HOOKS.ERRATA_PAGE.read_text()
    assert page == HOOKS.errata_page(page, audit_entries), "run: python docs/hooks.py errata"
    assert "| 15 | b22 |" in page


def test_the_bench_data_holds_every_figure_the_bench_measures(bench_result):
    data = json.loads(HOOKS.BENCH_DATA.read_text())
    shown = {HOOKS.figure_key(f["name"]) for f in data["figures"]}
    today = [f["name"] for f in bench_result["figures"]]
    missing = [name for name in today if HOOKS.figure_key(name) not in shown]
    assert not missing, (
        f"not in {HOOKS.BENCH_DATA.name}: {missing}; run: python docs/hooks.py bench"
    )
    stamp = data["stamp"]
    assert {"date", "cpu", "cores", "load_average", "semiflex_pin", "commit"} <= set(stamp)
    assert {"python", "numpy", "pinocchio"} <= set(data["machine"])
    text = HOOKS.bench_tables(data)
    assert stamp["date"] in text and data["machine"]["pinocchio"] in text
    for f in data["figures"]:
        assert f"| {f['name']} |" in text
    assert HOOKS.BENCH_MARKER in (REPO / "docs" / "performance.md").read_text()
