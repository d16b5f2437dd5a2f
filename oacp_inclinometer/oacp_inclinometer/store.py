"""Calibration store: one versioned file with the LUT tables and the temperature calibration.

File format (version 1)::

    OACP-CAL 1 <body length in bytes> <CRC32 of the body, 8 hex digits>\\n
    <body: UTF-8 JSON, exactly that many bytes>

The CRC is ``zlib.crc32`` over the body bytes.  :func:`load` refuses (raising :class:`CalibrationError`
with a one-line reason) a file with a wrong magic, an unsupported version, a body shorter or longer than
the header says (truncation / trailing data), a CRC mismatch, or content that does not parse.
Body keys: ``version``, ``created_utc``, ``source``, ``lut`` (``{key, roll: {keys, angles_deg}, pitch}``
or null), ``temperature`` (:meth:`TemperatureModel.to_dict`), ``meta`` (free-form: LP settings, sensor...).
"""
from __future__ import annotations

import json
import os
import time
import zlib
from dataclasses import dataclass, field

from .calibration import Lut, TemperatureModel

__all__ = ["Calibration", "CalibrationError", "save", "load", "loads", "dumps", "MAGIC", "VERSION"]

MAGIC = "OACP-CAL"
VERSION = 1


class CalibrationError(ValueError):
    """The calibration file is refused; ``str(e)`` is one line."""


@dataclass
class Calibration:
    lut: Lut | None = None
    temperature: TemperatureModel = field(default_factory=TemperatureModel)
    source: str = ""
    created_utc: str = ""
    meta: dict = field(default_factory=dict)

    def summary(self) -> str:
        parts = []
        if self.lut is not None:
            parts.append(f"LUT key {self.lut.key}: roll {self.lut.roll.keys.size} points "
                         f"[{self.lut.roll.angles_deg.min():g}, {self.lut.roll.angles_deg.max():g}] deg, "
                         f"pitch {self.lut.pitch.keys.size} points")
        else:
            parts.append("no LUT")
        parts.append(f"temperature model {self.temperature.model}")
        return ", ".join(parts)


def dumps(cal: Calibration) -> bytes:
    body = {
        "version": VERSION,
        "created_utc": cal.created_utc or time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "source": cal.source,
        "lut": None if cal.lut is None else cal.lut.to_dict(),
        "temperature": cal.temperature.to_dict(),
        "meta": cal.meta,
    }
    b = json.dumps(body, indent=1, sort_keys=True).encode("utf-8")
    header = f"{MAGIC} {VERSION} {len(b)} {zlib.crc32(b) & 0xFFFFFFFF:08x}\n".encode("ascii")
    return header + b


def save(path: str, cal: Calibration) -> None:
    data = dumps(cal)
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def loads(data: bytes) -> Calibration:
    nl = data.find(b"\n")
    if nl < 0 or nl > 200:
        raise CalibrationError("not an OACP calibration file (no header line)")
    try:
        magic, ver, length, crc = data[:nl].decode("ascii").split()
        length, crc = int(length), int(crc, 16)
    except (UnicodeDecodeError, ValueError):
        raise CalibrationError("not an OACP calibration file (bad header line)") from None
    if magic != MAGIC:
        raise CalibrationError(f"not an OACP calibration file (magic {magic!r})")
    if ver != str(VERSION):
        raise CalibrationError(f"unsupported calibration version {ver!r} (this software reads {VERSION})")
    body = data[nl + 1:]
    if len(body) < length:
        raise CalibrationError(f"truncated: body has {len(body)} of {length} bytes")
    if len(body) > length:
        raise CalibrationError(f"trailing data: body has {len(body)} bytes, header says {length}")
    got = zlib.crc32(body) & 0xFFFFFFFF
    if got != crc:
        raise CalibrationError(f"bad CRC32: stored {crc:08x}, computed {got:08x}")
    try:
        d = json.loads(body.decode("utf-8"))
        if int(d.get("version", -1)) != VERSION:
            raise CalibrationError(f"unsupported body version {d.get('version')!r}")
        lut = None if d.get("lut") is None else Lut.from_dict(d["lut"])
        temp = TemperatureModel.from_dict(d.get("temperature") or {"model": "none"})
    except CalibrationError:
        raise
    except (ValueError, KeyError, TypeError, AttributeError) as e:
        raise CalibrationError(f"invalid content: {str(e).splitlines()[0] if str(e) else type(e).__name__}") from None
    return Calibration(lut=lut, temperature=temp, source=str(d.get("source", "")),
                       created_utc=str(d.get("created_utc", "")), meta=dict(d.get("meta") or {}))


def load(path: str) -> Calibration:
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise CalibrationError(f"cannot read {path}: {e.strerror or e}") from None
    return loads(data)
