"""Large arrays travel as references to blobs: content hash, shape and dtype (docs/design.md §3).

A blob store keeps the bytes. Blobs are immutable and named by their content, so storing the same
array twice stores it once and a reference can be resolved by any process that shares the store.
"""

from __future__ import annotations

import hashlib
from typing import Protocol

import numpy as np
from pydantic import BaseModel

from coneqsa.errors import MessageError, Problem
from coneqsa.memo import BoundedMemo
from coneqsa.protocol.envelope import WIRE_CONFIG

__all__ = ["ArrayDigests", "BlobRef", "BlobStore", "MemoryBlobStore", "get_array", "put_array"]


class BlobRef(BaseModel):
    """A reference to an array in a blob store."""

    model_config = WIRE_CONFIG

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


class ArrayDigests:
    """The references and bytes of arrays that cannot change (read-only, owning their data), remembered by
    identity for the last ``size`` of them: an environment that hands out the very same view again (the
    built-in simulator does, ``sim.household``) has it hashed once. An entry holds its array, so the
    identity it is found by cannot pass to another array while it is remembered."""

    def __init__(self, size: int = 1024) -> None:
        self._items: BoundedMemo[tuple[np.ndarray, BlobRef, bytes]] = BoundedMemo(size)

    def get(self, array: np.ndarray) -> tuple[BlobRef, bytes] | None:
        hit = self._items.get(id(array))
        if hit is None or hit[0] is not array:
            return None
        return hit[1], hit[2]

    def put(self, array: np.ndarray, ref: BlobRef, data: bytes) -> None:
        if array.flags.writeable or array.base is not None:
            return  # it could change under us
        self._items.put(id(array), (array, ref, data))


def put_array(store: BlobStore, array: np.ndarray, digests: ArrayDigests | None = None) -> BlobRef:
    """Store ``array`` (C order) and return its reference (``digests``: arrays hashed before)."""
    hit = digests.get(array) if digests is not None else None
    if hit is not None:
        store.put(hit[0].sha256, hit[1])
        return hit[0]
    a = np.ascontiguousarray(array)
    data = a.tobytes()
    digest = hashlib.sha256(data)  # the bytes, then the dtype and shape (no concatenated copy)
    digest.update(a.dtype.str.encode())
    digest.update(str(a.shape).encode())
    key = digest.hexdigest()
    store.put(key, data)
    ref = BlobRef(sha256=key, shape=tuple(int(s) for s in a.shape), dtype=a.dtype.str)
    if digests is not None:
        digests.put(array, ref, data)
    return ref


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
