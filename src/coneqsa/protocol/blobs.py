"""Large arrays travel as references to blobs: content hash, shape and dtype (docs/design.md §3).

A blob store keeps the bytes. Blobs are immutable and named by their content, so storing the same
array twice stores it once and a reference can be resolved by any process that shares the store.
"""

from __future__ import annotations

import hashlib
from typing import Protocol

import numpy as np
from pydantic import BaseModel, ConfigDict

from coneqsa.errors import MessageError, Problem

__all__ = ["BlobRef", "BlobStore", "MemoryBlobStore", "get_array", "put_array"]


class BlobRef(BaseModel):
    """A reference to an array in a blob store."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    sha256: str
    shape: tuple[int, ...]
    dtype: str


class BlobStore(Protocol):
    """Content-addressed bytes: ``put`` returns the key, ``get`` the bytes (KeyError when absent)."""

    def put(self, key: str, data: bytes) -> None: ...
    def get(self, key: str) -> bytes: ...


class MemoryBlobStore:
    """The in-process blob store: a dict."""

    def __init__(self) -> None:
        self._blobs: dict[str, bytes] = {}

    def put(self, key: str, data: bytes) -> None:
        self._blobs.setdefault(key, data)

    def get(self, key: str) -> bytes:
        return self._blobs[key]

    def __len__(self) -> int:
        return len(self._blobs)


def put_array(store: BlobStore, array: np.ndarray) -> BlobRef:
    """Store ``array`` (C order) and return its reference."""
    a = np.ascontiguousarray(array)
    data = a.tobytes()
    digest = hashlib.sha256(data)  # the bytes, then the dtype and shape (no concatenated copy)
    digest.update(a.dtype.str.encode())
    digest.update(str(a.shape).encode())
    key = digest.hexdigest()
    store.put(key, data)
    return BlobRef(sha256=key, shape=tuple(int(s) for s in a.shape), dtype=a.dtype.str)


def get_array(store: BlobStore, ref: BlobRef) -> np.ndarray:
    """The array a reference names; a missing blob is a ``MessageError`` naming it."""
    try:
        data = store.get(ref.sha256)
    except KeyError:
        raise MessageError("blob not found", [Problem("blob", ref.sha256[:16], "not in the blob store")]) from None
    arr = np.frombuffer(data, dtype=np.dtype(ref.dtype))
    if arr.size != int(np.prod(ref.shape)):
        raise MessageError("blob does not match its reference",
                           [Problem("blob", ref.sha256[:16], f"{arr.size} values for shape {ref.shape}")])
    return arr.reshape(ref.shape)
