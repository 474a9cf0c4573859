"""What a model row of a sweep actually replied: parsed and cut-off calls, how often the replies
are one and the same, and whether its episodes are another agent's episodes move for move.

Usage: .venv/bin/python benchmarks/reply_audit.py runs/gemma-choices-generated/episodes.sqlite
       [--by level|set] [--against episodes.jsonl] [--out out.json]

A tiny untrained model can reach the goal without deciding anything: replying the same options
every turn is a policy too, and the grounded menu ranks its options. This script says how much of
a row is that. ``same reply`` is the share of parsed replies equal to the row's most common one
(printed below the table, per row kind: ``choices`` lists or ``skills`` action lists). With
``--against`` (a JSONL of episode records of another agent on the same levels and seeds, e.g.
``benchmarks/generated_sets.py --agents feedback-count-choices --records F``) it also counts the
episodes whose whole action sequence equals that agent's, and the solved ones among them.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
from collections import Counter
from pathlib import Path
from typing import Any

from cli_options import add_out, parse  # the CLI's option grammar
from sweep_table import group_of


def reply_key(parsed: dict[str, Any]) -> str:
    """The decision part of a parsed planner reply, as comparable text (reasoning left out)."""
    if "choices" in parsed:
        return json.dumps({"choices": parsed["choices"]})
    if "choice" in parsed:
        return json.dumps({"choice": parsed["choice"]})
    return json.dumps({"actions": parsed.get("actions")}, sort_keys=True)


def load_against(path: Path) -> dict[tuple[str, int], dict[str, Any]]:
    """Records of the other agent by (level, seed); a line that is not a record is an error."""
    out: dict[tuple[str, int], dict[str, Any]] = {}
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            out[(record["level"], int(record["seed"]))] = record
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            raise SystemExit(
                f"{path}:{n}: not an episode record (expected JSON with level, seed)"
            ) from None
    return out


def audit(rows: list[tuple[str, int, int, str]], by: str, against: dict | None) -> dict[str, Any]:
    """Per group: episodes, solved, calls, parsed, cut off, and the comparison with ``against``."""
    groups: dict[str, dict[str, Any]] = {}
    replies: Counter[str] = Counter()
    for level, seed, completed, text in rows:
        record = json.loads(text)
        g = groups.setdefault(
            group_of(level, by),
            {"episodes": 0, "solved": 0, "calls": 0, "parsed": 0, "cut_off": 0, "keys": []},
        )
        g["episodes"] += 1
        g["solved"] += int(bool(completed))
        for turn in record["turns"]:
            call = turn.get("call")
            if not call:
                continue
            g["calls"] += 1
            if call.get("error_kind") == "truncated":
                g["cut_off"] += 1
            if call.get("parsed"):
                g["parsed"] += 1
                key = reply_key(call["parsed"])
                g["keys"].append(key)
                replies[key] += 1
        if against is not None:
            other = against.get((level, int(seed)))
            if other is not None:
                g["compared"] = g.get("compared", 0) + 1
                same = other["actions"] == record["actions"]
                g["same_actions"] = g.get("same_actions", 0) + int(same)
                g["solved_both"] = g.get("solved_both", 0) + int(
                    bool(completed) and bool(other["completed"])
                )
                g["solved_other"] = g.get("solved_other", 0) + int(bool(other["completed"]))
    top = replies.most_common(1)[0][0] if replies else ""
    for g in groups.values():
        g["same_reply"] = sum(k == top for k in g.pop("keys"))
    return {"most_common_reply": top, "replies": sum(replies.values()), "groups": groups}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("db", help="a sweep database (episodes.sqlite)")
    parser.add_argument("--by", choices=("level", "set"), default="set")
    parser.add_argument("--against", default="", help="JSONL of another agent's records")
    add_out(parser)
    args = parse(parser)
    if not Path(args.db).is_file():
        parser.error(f"no sweep database at {args.db}; pass the episodes.sqlite of a sweep")
    against = load_against(Path(args.against)) if args.against else None
    con = sqlite3.connect(f"file:{args.db}?mode=ro", uri=True)
    rows = con.execute(
        "SELECT level, seed, completed, record FROM episodes ORDER BY position, seed"
    ).fetchall()
    result = audit(rows, args.by, against)
    head = "| group | episodes | solved | calls | parsed | cut off | same reply |"
    rule = "|---|---:|---:|---:|---:|---:|---:|"
    if against is not None:
        head += " compared | same actions | solved (other) | solved by both |"
        rule += "---:|---:|---:|---:|"
    print(head)
    print(rule)
    for name in sorted(result["groups"]):
        g = result["groups"][name]
        line = (
            f"| {name} | {g['episodes']} | {g['solved']} | {g['calls']} | {g['parsed']} | "
            f"{g['cut_off']} | {g['same_reply']} |"
        )
        if against is not None:
            line += (
                f" {g.get('compared', 0)} | {g.get('same_actions', 0)} | "
                f"{g.get('solved_other', 0)} | {g.get('solved_both', 0)} |"
            )
        print(line)
    print(f"\nmost common reply ({result['replies']} parsed in all): {result['most_common_reply']}")
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1), encoding="utf-8")


if __name__ == "__main__":
    main()
