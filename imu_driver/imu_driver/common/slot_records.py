"""Named records over flat float64 state arrays (pure numpy; the kernels' state layouts).

A kernel keeps its state in one flat float64 array (the storage and transport: nodes, batch engines, tests) and
defines the layout with slot constants.  :func:`slot_record` turns that layout into a structured dtype whose field
offsets *are* those slots, so ``state.view(dtype)[0]`` is a named view of the same memory: in numba a bare
pointer (no reference counting, the same machine code as the slot loads), on the Python side a ``numpy.record``
(:func:`record_view`).  Used by ``nmni_fusion.kernels``, ``nmni_fusion.magdist`` and
``oacp_inclinometer.kernels``.

A kernel without hand-kept slots describes its record by field list only: :func:`packed_record` lays the fields
(any numeric type, scalars or sub-arrays) out one after the other, 8-byte aligned, and :func:`record_buffer`
gives the flat int64 storage it is viewed from.  :class:`SpecRecord` derives a kernel's parameter record from a
``ParamSpec`` (one params struct: field names, conversions, packer and decoder from the spec; nothing by hand).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

__all__ = ["slot_record", "record_view", "packed_record", "record_buffer", "SpecRecord"]


def slot_record(fields, size: int) -> np.dtype:
    """A structured float64 dtype over ``size`` slots.  ``fields``: ``(name, first slot, shape)`` per field, shape
    ``()`` = a scalar, a tuple = a float64 sub-array, or a nested record dtype (e.g. another :func:`slot_record`)."""

    def fmt(shape):
        if isinstance(shape, np.dtype):
            return shape
        return (np.float64, shape) if shape else np.float64

    return np.dtype(
        {
            "names": [f[0] for f in fields],
            "formats": [fmt(f[2]) for f in fields],
            "offsets": [8 * f[1] for f in fields],
            "itemsize": 8 * size,
        }
    )


def record_view(a, dtype: np.dtype):
    """Python side: the flat array ``a`` as a ``numpy.record`` of ``dtype``, sharing its memory."""
    return np.asarray(a).view(dtype).view(np.recarray)[0]


def packed_record(fields) -> np.dtype:
    """A structured dtype with ``fields`` one after the other, each starting on an 8-byte boundary.
    ``fields``: ``(name, type)`` or ``(name, type, shape)`` (shape: a sub-array, e.g. one value per channel or
    a ring buffer); the item size is a multiple of 8, so the record is a view of a :func:`record_buffer`."""
    names, formats, offsets = [], [], []
    off = 0
    for f in fields:
        name, typ = f[0], f[1]
        shape = f[2] if len(f) > 2 else ()
        dt = np.dtype((typ, shape)) if shape else np.dtype(typ)
        names.append(name)
        formats.append(dt)
        offsets.append(off)
        off = (off + dt.itemsize + 7) // 8 * 8
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": max(off, 8)})


def record_buffer(dtype: np.dtype) -> np.ndarray:
    """Zeroed flat int64 storage of one ``dtype`` record (``buf.view(dtype)[0]`` in a kernel,
    :func:`record_view` in Python)."""
    if dtype.itemsize % 8:
        raise ValueError(f"record size {dtype.itemsize} is not a multiple of 8")
    return np.zeros(dtype.itemsize // 8, np.int64)


def _constant(c: float) -> Callable[[Any], float]:
    return lambda _v: c


class SpecRecord:
    """The kernel parameter record of one or more ``ParamSpec`` s, derived from the specs (one params struct).

    Every numeric parameter (``read_only`` node options excluded) becomes a field of the same name: ints as int64,
    floats as float64.  With ``flags=True`` bools are int64 0/1 fields and strings with ``choices`` int64 codes
    (the index in ``choices``; see :meth:`codes`); other strings are always left out.  A parameter in seconds (unit ``s``) also appears as int64
    nanoseconds (``<name without _s>_ns``, rounded; ``seconds_ns=False`` leaves them out), one in degrees
    (unit ``deg`` or ``deg/s``) also in radians (``<name without _deg>_rad``, rad or rad/s).

    Fields that are not parameters are declared here too, once, by name:

    * ``constants``: ``{name: value}``, the same float64 value in every record;
    * ``derived``: ``{name: (type, fn)}``, ``fn(v)`` of the parameter values (``v.<parameter>``);
    * ``extra``: ``{name: type}``, values resolved by the caller, given to :meth:`pack` as keywords.

    :meth:`pack` fills a buffer from spec instances, :meth:`view` decodes one."""

    def __init__(
        self,
        spec,
        *,
        constants: dict | None = None,
        exclude=(),
        derived: dict | None = None,
        extra: dict | None = None,
        seconds_ns: bool = True,
        flags: bool = False,
    ):
        import math

        self.specs = tuple(spec) if isinstance(spec, (tuple, list)) else (spec,)
        self.spec = self.specs[0]
        self.constants = dict(constants or {})
        self.extra = dict(extra or {})
        self._codes: dict[str, dict] = {}
        conv: list[tuple[str, str | None, Any, Callable[[Any], Any]]] = []  # (field, spec name, type, convert)
        for sp in self.specs:
            for info in sp.infos():
                if info.read_only or info.name in exclude:
                    continue
                if info.type is bool and flags:
                    conv.append((info.name, info.name, np.int64, lambda v: 1 if v else 0))
                    continue
                if info.type is str:
                    if info.choices and flags:
                        codes = {c: i for i, c in enumerate(info.choices)}
                        self._codes[info.name] = codes
                        conv.append((info.name, info.name, np.int64, codes.__getitem__))
                    continue
                if info.type not in (int, float):
                    continue
                if info.type is int:
                    conv.append((info.name, info.name, np.int64, int))
                    continue
                conv.append((info.name, info.name, np.float64, float))
                if info.unit == "s" and seconds_ns:
                    base = info.name[:-2] if info.name.endswith("_s") else info.name
                    conv.append((base + "_ns", info.name, np.int64, lambda v: int(round(v * 1e9))))
                elif info.unit in ("deg", "deg/s"):
                    base = info.name[:-4] if info.name.endswith("_deg") else info.name
                    conv.append((base + "_rad", info.name, np.float64, math.radians))
        for name, value in self.constants.items():
            conv.append((name, None, np.float64, _constant(float(value))))
        self._derived = [(name, typ, fn) for name, (typ, fn) in (derived or {}).items()]
        names = [c[0] for c in conv] + [d[0] for d in self._derived] + list(self.extra)
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"{'/'.join(s.__name__ for s in self.specs)}: duplicate record fields {dup}")
        self._conv = conv
        self.dtype = packed_record(
            [(c[0], c[2]) for c in conv] + [(d[0], d[1]) for d in self._derived] + list(self.extra.items())
        )

    @property
    def names(self) -> list[str]:
        return [c[0] for c in self._conv] + [d[0] for d in self._derived] + list(self.extra)

    def codes(self, name: str) -> dict:
        """``{choice: code}`` of a string parameter with choices (the value its field holds)."""
        return dict(self._codes[name])

    def pack(self, params, out: np.ndarray | None = None, **extra) -> np.ndarray:
        """The record of ``params`` (an instance of the spec, or a sequence with one instance per spec, missing
        specs at their defaults) in a flat int64 buffer (``out`` reused); ``extra``: the caller-resolved fields."""
        given = list(params) if isinstance(params, (tuple, list)) else [params]
        by_spec = {}
        for inst in given:
            sp = next((s for s in self.specs if isinstance(inst, s)), None)
            if sp is None:
                names = "/".join(s.__name__ for s in self.specs)
                raise TypeError(f"expected {names}, got {type(inst).__name__}")
            by_spec[sp] = inst
        insts = [by_spec.get(s) or s() for s in self.specs]
        missing = sorted(set(self.extra) - set(extra))
        unknown = sorted(set(extra) - set(self.extra))
        if missing or unknown:
            raise TypeError(f"record extras: missing {missing}, unknown {unknown}")

        class _Values:
            def __getattr__(self, name):
                for inst in insts:
                    if hasattr(inst, name):
                        return getattr(inst, name)
                raise AttributeError(name)

        values = _Values()
        buf = record_buffer(self.dtype) if out is None else out
        r = buf.view(self.dtype)[0]
        for name, src, _, fn in self._conv:
            r[name] = fn(getattr(values, src) if src is not None else None)
        for name, _, fn in self._derived:
            r[name] = fn(values)
        for name, value in extra.items():
            r[name] = value
        return buf

    def view(self, buf: np.ndarray):
        """Python side: a packed buffer as a ``numpy.record`` (named fields, same memory)."""
        return record_view(buf, self.dtype)
