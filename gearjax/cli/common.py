"""Shared pieces of the command line: the user-error type and the JSON writer."""

from __future__ import annotations

import json

import numpy as np


class UserError(Exception):
    """An error in what the user asked for; printed as one line, exit code 2."""


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    try:
        return np.asarray(obj).tolist()
    except Exception:  # pragma: no cover - last resort
        return str(obj)


def _json_text(obj, *, indent: int = 2, width: int = 100) -> str:
    """Readable JSON: objects indented, lists of numbers/strings packed on lines of at most
    `width` characters (a 400-sample curve takes ~40 short lines instead of one 8 kB line)."""
    obj = json.loads(json.dumps(obj, default=_json_default))  # plain Python types

    def scalar(x) -> bool:
        return not isinstance(x, (dict, list))

    def fmt(o, level: int, used: int) -> str:
        pad, inner = " " * (indent * level), " " * (indent * (level + 1))
        if isinstance(o, dict) and o:
            items = []
            for k, v in o.items():
                head = f"{inner}{json.dumps(k)}: "
                items.append(head + fmt(v, level + 1, len(head)))
            return "{\n" + ",\n".join(items) + "\n" + pad + "}"
        if isinstance(o, list) and o:
            if all(scalar(x) for x in o):
                parts = [json.dumps(x) for x in o]
                one = "[" + ", ".join(parts) + "]"
                if used + len(one) + 1 <= width:
                    return one
                lines, cur = [], ""
                for part in parts:
                    if cur and len(inner) + len(cur) + len(part) + 1 > width:
                        lines.append(inner + cur.rstrip())
                        cur = ""
                    cur += part + ", "
                lines.append(inner + cur.rstrip().rstrip(","))
                return "[\n" + "\n".join(lines) + "\n" + pad + "]"
            return "[\n" + ",\n".join(inner + fmt(x, level + 1, len(inner)) for x in o) + "\n" + pad + "]"
        return json.dumps(o)

    return fmt(obj, 0, 0)


def _print_json(obj) -> None:
    print(_json_text(obj))


