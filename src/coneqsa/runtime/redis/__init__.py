"""The Redis runtime: module roles as services on Redis Streams, and the kernel's lockstep transport.

Needs the ``redis`` extra (redis-py), imported lazily by ``_client``; its errors are translated into
``BrokerError`` and its subclasses at this package's boundary. See docs/design.md §10 for the stream
layout and the delivery guarantees.
"""

from coneqsa.runtime.redis._client import connect, redact
from coneqsa.runtime.redis._errors import BrokerError, BrokerUnreachableError, DeliveryError, PluginFailed
from coneqsa.runtime.redis._keys import Keys

__all__ = ["BrokerError", "BrokerUnreachableError", "DeliveryError", "Keys", "PluginFailed", "connect", "redact"]
