"""JSON files read by pydantic models, with one line a person can act on when one is wrong.

The models (``task.json``, ``objects.json``) declare each key with its type, bounds and a
``description`` of what it must be ("a finite number", "a list of 3 numbers");
:func:`problem` turns the first validation error into ``'primary.a' must be a finite number,
got '3cm'`` — the key as dotted path, what it must be, what it was. Callers add the file.
"""

from __future__ import annotations

import re
import sys
from typing import Annotated, Any, get_args, get_origin

import numpy as np
from pydantic import AllowInfNan, BaseModel, Strict, ValidationError
from pydantic.fields import FieldInfo

__all__ = [
    "MAX_JSON_DEPTH",
    "MAX_JSON_DIGITS",
    "Number",
    "Text",
    "json_depth",
    "json_outline_problem",
    "problem",
]

# Deepest nesting of arrays and objects accepted in a JSON text: the files and requests of this
# program need 4; json.loads recurses per level and fails (RecursionError) near 1000.
MAX_JSON_DEPTH = 32
# Most digits in a row in a JSON number: json.loads cannot read a longer integer (Python's
# default int-from-text limit, a ValueError that is not a JSON error); no value here needs 20.
MAX_JSON_DIGITS = 4300
_JSON_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)
_DIGITS = re.compile(rb"[0-9]+")

# A JSON number that is finite (no bool, no string, no NaN/Infinity, no 1e400 integer).
Number = Annotated[float, Strict(), AllowInfNan(False)]
# A JSON string (no number coerced into one).
Text = Annotated[str, Strict()]

_LARGEST_FLOAT = sys.float_info.max
_OBJECT_ERRORS = frozenset({"model_type", "model_attributes_type", "dict_type"})


def _inner_model(annotation: Any) -> Any:
    """The model (or ``dict[str, Model]``) inside an annotation such as ``Model | None``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if get_origin(annotation) is dict:
        return annotation
    for arg in get_args(annotation):
        found = _inner_model(arg)
        if found is not None:
            return found
    return None


def _resolve(model: type[BaseModel], loc: tuple[int | str, ...]) -> tuple[Any, FieldInfo | None]:
    """The model or dict type that holds the last key of ``loc``, and that key's field."""
    holder: Any = model
    info: FieldInfo | None = None
    for part in loc:
        if isinstance(holder, type) and issubclass(holder, BaseModel):
            info = holder.model_fields.get(str(part))
            holder = None if info is None else _inner_model(info.annotation)
        elif get_origin(holder) is dict:
            info, holder = None, _inner_model(get_args(holder)[1])
        else:
            break
    return holder, info


def _field_loc(loc: tuple[int | str, ...]) -> tuple[int | str, ...]:
    """``loc`` up to the key a person wrote (list indices and union tags dropped)."""
    out: list[int | str] = []
    for part in loc:
        if isinstance(part, int):
            break
        out.append(part)
    return tuple(out)


def _value_at(data: Any, loc: tuple[int | str, ...]) -> Any:
    for part in loc:
        data = data[part]
    return data


def _dotted(loc: tuple[int | str, ...]) -> str:
    return ".".join(str(p) for p in loc)


def problem(exc: ValidationError, model: type[BaseModel], data: Any, top: str) -> str:
    """The first problem of ``exc`` (from ``model.model_validate(data)``) as one line.

    Args:
        exc: The validation error.
        model: The model that raised it.
        data: The decoded JSON it was given.
        top: How to call the whole document (``"task.json"``).
    """
    errors = exc.errors()
    first = errors[0]
    loc = tuple(first["loc"])
    if first["type"] == "extra_forbidden":
        parent = loc[:-1]
        unknown = [
            _dotted(tuple(e["loc"]))
            for e in errors
            if e["type"] == "extra_forbidden" and tuple(e["loc"])[:-1] == parent
        ]
        holder, _ = _resolve(model, parent)
        is_model = isinstance(holder, type) and issubclass(holder, BaseModel)
        allowed = list(holder.model_fields) if is_model else []
        where = f"'{_dotted(parent)}'" if parent else top
        return (
            f"unknown key(s) {', '.join(repr(u) for u in unknown)} in {where}; "
            f"allowed: {', '.join(allowed)}"
        )
    if first["type"] in _OBJECT_ERRORS and _field_loc(loc) == loc:
        where = f"'{_dotted(loc)}'" if loc else top
        return f"{where} must be a JSON object, got {type(first['input']).__name__}"
    if first["type"] == "missing" and _field_loc(loc) == loc:
        return f"'{_dotted(loc)}' is missing"
    key = _field_loc(loc)
    _, info = _resolve(model, key)
    expected = (info.description if info is not None else None) or first["msg"].lower()
    try:
        value = _value_at(data, key)
    except (KeyError, IndexError, TypeError):
        value = first["input"]
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > _LARGEST_FLOAT:
        shown = f"an integer of {len(str(abs(value)))} digits"  # 1e400 written out in full
    else:
        shown = repr(value)
    return f"'{_dotted(key)}' must be {expected}, got {shown}"


def _outside_strings(text: str | bytes) -> bytes:
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    return _JSON_STRING.sub(b"", data)


def _depth(outside: bytes) -> int:
    codes = np.frombuffer(outside, dtype=np.uint8)
    step = np.isin(codes, (0x5B, 0x7B)).astype(np.int64) - np.isin(codes, (0x5D, 0x7D))
    return int(np.cumsum(step).max(initial=0))


def json_depth(text: str | bytes) -> int:
    """Deepest nesting of ``[`` / ``{`` in a JSON text (0 for a scalar), without parsing it:
    O(len) time and memory, whatever the depth. Brackets inside strings do not count."""
    return _depth(_outside_strings(text))


def json_outline_problem(text: str | bytes) -> str | None:
    """Why a JSON text is refused before it is parsed (nested deeper than
    :data:`MAX_JSON_DEPTH`, or a number with more than :data:`MAX_JSON_DIGITS` digits in a
    row), or ``None``; O(len), without parsing it."""
    outside = _outside_strings(text)
    if (depth := _depth(outside)) > MAX_JSON_DEPTH:
        return f"JSON nested {depth} levels deep; at most {MAX_JSON_DEPTH} are accepted"
    digits = max((len(m) for m in _DIGITS.findall(outside)), default=0)
    if digits > MAX_JSON_DIGITS:
        return f"a number with {digits} digits; at most {MAX_JSON_DIGITS} are accepted"
    return None
