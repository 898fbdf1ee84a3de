"""Saving stable-baselines3 models as byte-deterministic zip files.

SB3 stamps three members of its zip (``data``, ``_stable_baselines3_version``,
``system_info.txt``) with the wall clock, so the same weights saved twice differ
in their bytes, and every job downstream of a recomputed model would miss the
output cache; it also pickles attributes of the attempt (:data:`VOLATILE`) and
writes the memory addresses of class attributes into the reprs of its ``data``
member, in the order the process set them. Here the attributes are left out, the
addresses dropped, the attributes sorted and every member
gets the zip format's earliest date, in SB3's member order, so equal weights give
equal files in any process.
"""

from __future__ import annotations

import io
import json
import os
import re
import zipfile
from typing import Any

from cpd.store.provenance import atomic_path

ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)
"""The earliest date a zip member can carry; torch's own members use it too."""

ADDRESS = re.compile(rb" at 0x[0-9a-f]+")
"""A memory address in a repr: SB3's ``data`` member describes each class attribute by its
repr beside the pickle it loads from, and those reprs name where the process put it."""

VOLATILE = ("start_time", "ep_info_buffer", "_num_timesteps_at_start")
"""Attributes SB3 would pickle into ``data`` that depend on the attempt, not on the training:
wall-clock times (``learn``'s start; the Monitor's episode times) and the step the last
``learn`` call began at (a resumed job's differs). Logging only, so a loaded model trains
the same without, and a resumed training saves the bytes of an uninterrupted one."""


def _canonical_data(content: bytes) -> bytes:
    """SB3's ``data`` member without memory addresses and with its attributes in sorted order
    (a loaded model's ``__dict__`` holds them in another order than a new one's)."""
    attributes = json.loads(ADDRESS.sub(b"", content))
    return json.dumps(attributes, indent=4, sort_keys=True).encode()


def normalized_zip(data: bytes) -> bytes:
    """``data`` (an SB3 zip archive) with every member's date set to :data:`ZIP_EPOCH` and
    the memory addresses of its ``data`` member's reprs removed, its attributes sorted."""
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as source, zipfile.ZipFile(out, "w") as target:
        for member in source.infolist():
            fixed = zipfile.ZipInfo(member.filename, date_time=ZIP_EPOCH)
            fixed.compress_type = member.compress_type
            fixed.external_attr = member.external_attr
            content = source.read(member)
            if member.filename == "data":  # JSON; the reprs are informative only
                content = _canonical_data(content)
            target.writestr(fixed, content)
    return out.getvalue()


def save_model(model: Any, path: str | os.PathLike[str]) -> None:
    """Save an SB3 model where ``PPO.load(path)`` reads it: atomically, and byte for byte
    the same whenever the weights (and versions) are."""
    buffer = io.BytesIO()
    model.save(buffer, exclude=list(VOLATILE))
    with atomic_path(path) as tmp:
        tmp.write_bytes(normalized_zip(buffer.getvalue()))
