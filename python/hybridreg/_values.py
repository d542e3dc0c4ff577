"""Value equality for the result types: they hold NumPy arrays, whose ``==`` is elementwise."""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, Dict, Tuple, Type, TypeVar

import numpy as np

if TYPE_CHECKING:
    from _typeshed import DataclassInstance


def same_value(a: Any, b: Any) -> bool:
    """Whether a and b hold the same values: arrays by shape, dtype kind and elements, NaN
    equal to NaN (a copy of a result must equal it), containers and dataclasses item by item."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)):
            return False
        if a.shape != b.shape or a.dtype.kind != b.dtype.kind:
            return False
        return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return (
            type(a) is type(b) and len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
        )
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same_value(a[k], b[k]) for k in a)
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(
            same_value(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    return bool(a == b)


_ARRAY_FIELDS: Dict[type, Tuple[str, ...]] = {}


def _array_fields(cls: type) -> Tuple[str, ...]:
    """The fields of a result dataclass declared as arrays (``np.ndarray`` or
    ``Optional[np.ndarray]``), found once per class: a public D-K call builds five
    results, and looking at every field of each was a third of the call's Python time."""
    names = _ARRAY_FIELDS.get(cls)
    if names is None:
        names = tuple(
            f.name
            for f in dataclasses.fields(cls)
            if f.type in ("np.ndarray", "Optional[np.ndarray]")
        )
        _ARRAY_FIELDS[cls] = names
    return names


_DEFAULTS: Dict[type, Tuple[int, Dict[str, Any]]] = {}

T = TypeVar("T", bound="DataclassInstance")


def build(cls: Type[T], values: Dict[str, Any]) -> T:
    """``cls(**values)`` for a frozen result dataclass, fields not in values at their
    defaults, without calling its ``__init__``: a frozen dataclass's ``__init__`` sets each
    field by ``object.__setattr__``: built that way, the six results of a public D-K call
    at n = 20 took it from 112 to 123 us (bench/compare.py --sizes 20 --budget 0.3, two
    runs each, at load 4-7). The arrays are frozen as ``__post_init__`` does."""
    known = _DEFAULTS.get(cls)
    if known is None:
        fields = dataclasses.fields(cls)
        defaults = {f.name: f.default for f in fields if f.default is not dataclasses.MISSING}
        known = _DEFAULTS[cls] = (len(fields), defaults)
    count, defaults = known
    instance = object.__new__(cls)
    state = instance.__dict__
    state.update(defaults)
    state.update(values)
    if len(state) != count:
        names = {f.name for f in dataclasses.fields(cls)}
        missing, unknown = names - set(state), set(state) - names
        raise TypeError(f"{cls.__name__}: missing fields {missing}, unknown {unknown}")
    for name in _array_fields(cls):
        value = state[name]
        if value is not None:
            value.setflags(write=False)
    return instance


class Value:
    """Base of the frozen result dataclasses that hold arrays (declared with ``eq=False``):
    they compare by :func:`same_value`, are not hashable, as arrays are not, and freeze
    their arrays (results are values)."""

    def __post_init__(self) -> None:
        for name in _array_fields(type(self)):
            value = getattr(self, name)
            if value is not None:
                value.setflags(write=False)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return same_value(self, other)

    # Defining __eq__ without __hash__ sets __hash__ to None: not hashable, and the
    # subclasses' dataclass(eq=False) keeps it so.
