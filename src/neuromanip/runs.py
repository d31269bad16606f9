"""Run folders: atomic writes of JSON, metrics and safetensors checkpoints, and resume.

Every write goes to a temporary file in the target folder, is fsynced and then renamed
over the target, so a reader (or a run killed with SIGKILL at any instant) sees either the
old file or the new one, never a torn one.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from neuromanip.config import to_jsonable as to_jsonable
from neuromanip.errors import UserError

CHECKPOINT_FORMAT = "neuromanip-checkpoint"
CHECKPOINT_VERSION = 1


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, rename)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp_name, target)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    _fsync_dir(target.parent)


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write ``obj`` as indented JSON, atomically."""
    text = json.dumps(to_jsonable(obj), indent=2, sort_keys=True, allow_nan=False)
    atomic_write_bytes(path, (text + "\n").encode())


def append_jsonl(path: str | os.PathLike[str], record: Mapping[str, Any]) -> None:
    """Append one JSON line and fsync it (a torn last line is skipped by ``read_jsonl``)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    line = json.dumps(to_jsonable(record), sort_keys=True) + "\n"
    with open(target, "a", encoding="utf-8") as handle:
        handle.write(line)
        handle.flush()
        os.fsync(handle.fileno())


def read_jsonl(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a metrics file, ignoring a torn final line left by a killed run."""
    target = Path(path)
    if not target.exists():
        return []
    records = []
    for line in target.read_text(encoding="utf-8").splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return records


def truncate_jsonl(path: str | os.PathLike[str], keep: int) -> None:
    """Keep only the first ``keep`` complete records (used when resuming a checkpoint)."""
    records = read_jsonl(path)[:keep]
    text = "".join(json.dumps(r, sort_keys=True) + "\n" for r in records)
    atomic_write_bytes(path, text.encode())


def save_checkpoint(
    path: str | os.PathLike[str],
    tensors: Mapping[str, torch.Tensor],
    metadata: Mapping[str, Any],
    *,
    kind: str,
) -> None:
    """Save tensors as safetensors with JSON metadata, atomically.

    The metadata records the format, version and ``kind`` (e.g. ``"dqn-ensemble"``) so
    that loading a foreign file fails with a clear message.
    """
    meta = {
        "format": CHECKPOINT_FORMAT,
        "version": str(CHECKPOINT_VERSION),
        "kind": kind,
        "json": json.dumps(to_jsonable(metadata), sort_keys=True),
    }
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    os.close(fd)
    try:
        contiguous = {k: v.detach().contiguous().cpu() for k, v in tensors.items()}
        save_file(contiguous, tmp_name, metadata=meta)
        with open(tmp_name, "rb") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp_name, target)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    _fsync_dir(target.parent)


def load_checkpoint(
    path: str | os.PathLike[str], *, kind: str | None = None
) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Load a checkpoint written by ``save_checkpoint``; raise ``UserError`` if it is not one."""
    target = Path(path)
    if not target.is_file():
        raise UserError(f"checkpoint: {str(target)!r} does not exist or is not a file")
    try:
        from safetensors import safe_open

        with safe_open(str(target), framework="pt") as handle:
            meta = handle.metadata() or {}
        tensors = load_file(str(target))
    except (SafetensorError, OSError, ValueError, RuntimeError) as exc:
        raise UserError(
            f"checkpoint: {str(target)!r} is not a readable safetensors file ({exc})"
        ) from None
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise UserError(f"checkpoint: {str(target)!r} is not a neuromanip checkpoint")
    if kind is not None and meta.get("kind") != kind:
        raise UserError(
            f"checkpoint: {str(target)!r} holds a {meta.get('kind')!r}, expected {kind!r}"
        )
    return tensors, json.loads(meta.get("json", "{}"))
