"""Reading the fields of a JSON record, each with the type it should have: a record from a log
written elsewhere says which field is wrong (:class:`RecordError`) instead of crashing the reader.
numpy is imported only to read an array, so that the compiler, which uses :class:`RecordError`
through the overrides, does not load it."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    FloatArray = NDArray[np.float64]


class RecordError(ValueError):
    """A JSON document that is not the record it should be; the message names the field."""


def field(doc: Any, key: str, what: str) -> Any:
    if not isinstance(doc, Mapping):
        raise RecordError(f"{what}: expected an object, found {type(doc).__name__}")
    if key not in doc:
        raise RecordError(f"{what}: no field '{key}'")
    return doc[key]


def number(doc: Any, key: str, what: str, *, nullable: bool = False) -> float:
    """A float field; ``nullable``: a null (a non-finite number in the log) reads as NaN."""
    value = field(doc, key, what)
    if value is None and nullable:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RecordError(f"{what}: field '{key}' should be a number, found {value!r}")
    return float(value)


def optional_number(doc: Any, key: str, what: str) -> float | None:
    return None if field(doc, key, what) is None else number(doc, key, what)


def integer(doc: Any, key: str, what: str) -> int:
    value = field(doc, key, what)
    if isinstance(value, bool) or not isinstance(value, int):
        raise RecordError(f"{what}: field '{key}' should be an integer, found {value!r}")
    return value


def optional_integer(doc: Any, key: str, what: str) -> int | None:
    return None if field(doc, key, what) is None else integer(doc, key, what)


def text(doc: Any, key: str, what: str) -> str:
    value = field(doc, key, what)
    if not isinstance(value, str):
        raise RecordError(f"{what}: field '{key}' should be a string, found {value!r}")
    return value


def flag(doc: Any, key: str, what: str) -> bool:
    value = field(doc, key, what)
    if not isinstance(value, bool):
        raise RecordError(f"{what}: field '{key}' should be true or false, found {value!r}")
    return value


def names(doc: Any, key: str, what: str) -> tuple[str, ...]:
    value = field(doc, key, what)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise RecordError(f"{what}: field '{key}' should be a list of names, found {value!r}")
    return tuple(value)


def items(doc: Any, key: str, what: str) -> list[Any]:
    value = field(doc, key, what)
    if not isinstance(value, list):
        raise RecordError(f"{what}: field '{key}' should be a list, found {value!r}")
    return value


def finite_lists(values: Any) -> Any:
    """A float array as nested lists, with non-finite entries as None (JSON has no NaN)."""
    import numpy as np  # here, not at the top: the compiler (and lint) import this module

    a = np.asarray(values, dtype=np.float64)
    if np.isfinite(a).all():
        return a.tolist()  # the same Python floats, without the object array
    out = a.astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()


def array(doc: Any, key: str, what: str, shape: tuple[int | None, ...]) -> FloatArray:
    """A float array field; ``null`` entries read as NaN. ``shape``: None for any length."""
    import numpy as np

    value = field(doc, key, what)
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        a = None
    if a is not None and a.size == 0 and a.ndim < len(shape):
        # [] or [[], []] carry no inner lengths: an empty array of the shape asked for
        target = tuple(0 if d is None else d for d in shape)
        if 0 in target:
            a = a.reshape(target)
    if (
        a is None
        or a.ndim != len(shape)
        or any(d is not None and d != n for d, n in zip(shape, a.shape, strict=True))
    ):
        shown = ", ".join("*" if d is None else str(d) for d in shape)
        raise RecordError(f"{what}: field '{key}' should be numbers of shape ({shown})")
    return a
