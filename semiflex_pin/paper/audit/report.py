"""The audit's verdicts (:class:`AuditEntry`) and their formats: a table, JSON, Markdown."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable
from dataclasses import dataclass

__all__ = ["AuditEntry", "errata_markdown", "format_table", "to_json"]


@dataclass(frozen=True)
class AuditEntry:
    """The verdict on one printed quantity of the paper.

    Attributes:
        equation: Equation number as printed, e.g. ``"35"``.
        quantity: What is checked, e.g. ``"o_x"``, ``"b22"`` or ``"Rot(y, dβ)"``.
        matches: Whether the printed form equals the derivation identically.
        printed: The printed form, transcribed as printed (errors included).
        derived: The derived form (a corrected expression where ``matches`` is False).
        note: In plain words, what is wrong (or a remark on how the print was read).
    """

    equation: str
    quantity: str
    matches: bool
    printed: str
    derived: str
    note: str


def format_table(entries: Iterable[AuditEntry]) -> str:
    """Format entries as a fixed-width table.

    Args:
        entries: Audit entries, e.g. from :func:`run_audit`.

    Returns:
        Columns equation, quantity, matches (yes/NO) and, where the print does not match, the
        corrected (derived) expression.
    """
    rows = [
        (e.equation, e.quantity, "yes" if e.matches else "NO", "" if e.matches else e.derived)
        for e in entries
    ]
    header = ("eq", "quantity", "matches", "corrected expression (where not matching)")
    w0 = max([len(header[0])] + [len(r[0]) for r in rows])
    w1 = max([len(header[1])] + [len(r[1]) for r in rows])
    w2 = len(header[2])
    lines = [f"{header[0]:<{w0}}  {header[1]:<{w1}}  {header[2]:<{w2}}  {header[3]}"]
    lines.append(f"{'-' * w0}  {'-' * w1}  {'-' * w2}  {'-' * len(header[3])}")
    lines += [f"{r[0]:<{w0}}  {r[1]:<{w1}}  {r[2]:<{w2}}  {r[3]}".rstrip() for r in rows]
    return "\n".join(lines)


def to_json(entries: Iterable[AuditEntry]) -> str:
    """Serialise entries as a JSON list of objects.

    Args:
        entries: Audit entries.

    Returns:
        JSON text; each object has ``equation`` (str), ``quantity``, ``matches`` (bool),
        ``printed``, ``derived`` and ``note``.
    """
    return json.dumps([dataclasses.asdict(e) for e in entries], ensure_ascii=False, indent=2)


def errata_markdown(entries: Iterable[AuditEntry]) -> str:
    """Markdown table of the mismatches, for the README.

    Args:
        entries: Audit entries.

    Returns:
        A Markdown table with columns Eq., Quantity, Printed, Derivation, What is wrong.
    """

    def cell(text: str, code: bool = False) -> str:
        text = text.replace("|", "\\|")
        return f"`{text}`" if code and text else text

    lines = [
        "| Eq. | Quantity | Printed | Derivation | What is wrong |",
        "|---|---|---|---|---|",
    ]
    for e in entries:
        if not e.matches:
            lines.append(
                f"| {e.equation} | {cell(e.quantity)} | {cell(e.printed, True)} | "
                f"{cell(e.derived, True)} | {cell(e.note)} |"
            )
    return "\n".join(lines)
