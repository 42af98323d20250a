"""The Redis runtime's errors, all ``ConEQsAError``; redis-py's own never cross this package's boundary.

::

    ConEQsAError
    ├── BackendUnavailableError   redis-py is not installed (the ``redis`` extra)
    └── BrokerError               Redis refused, failed or answered something unexpected
        ├── BrokerUnreachableError  no connection (refused, timed out, TLS failed)
        └── DeliveryError           a lockstep delivery got no reply in time, or its message was dead-lettered
            └── PluginFailed        ... because a plugin's implementation raised in the handler (that episode fails)

Messages name the Redis URL with its password replaced (``redact``), never the credentials.
"""

from __future__ import annotations

from coneqsa.errors import ConEQsAError

__all__ = ["PLUGIN_FAILED", "BrokerError", "BrokerUnreachableError", "DeliveryError", "PluginFailed"]

#: How a dead letter's reason starts when a plugin's implementation raised (the service does not retry it:
#: the same input raises again).
PLUGIN_FAILED = "plugin failed: "


class BrokerError(ConEQsAError):
    """Redis failed or refused a command."""


class BrokerUnreachableError(BrokerError):
    """Redis cannot be reached (connection refused or reset, timeout, TLS handshake)."""


class DeliveryError(BrokerError):
    """A message sent to a service got no reply in time, or the service dead-lettered it."""


class PluginFailed(DeliveryError):
    """A service dead-lettered a message because a plugin's implementation raised while handling it: the
    episode fails (naming the plugin), the run goes on."""
