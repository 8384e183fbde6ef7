"""What a node does with a bad input message: drop it, count it, say so (issue #8).

Every subscription callback of the graph nodes first turns its message into arrays
(hoop_graph.msg_conv, which raises MessageError on wrong names, sizes or non-finite
values), then checks its stamp here (`InputGuard.accept_stamp`): a stamp equal to the last
accepted one on the topic is a duplicate, an earlier one is out of order (a jump back of
more than CLOCK_JUMP_NS is reported as a clock jump: a bag looping, a plant restarted), one
more than FUTURE_TOLERANCE_NS ahead of the node's clock comes from the future. A rejected
message is never used: the callback returns after `InputGuard.drop`, which counts it per
(topic, reason) and logs the first of each kind and then every LOG_EVERY-th.

The counts go to /diagnostics (`diagnostic_values`): `dropped_messages` (total),
`dropped <topic> <reason>` per kind, `last_dropped` (the last reason in words); the node's
level is raised to WARN while new drops keep coming (`drops_since_last_report`).

ROS-free (stamps are integer ns) so that the property tests drive it directly.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from hoop_graph.msg_conv import NS_PER_S, MessageError

FUTURE_TOLERANCE_NS = NS_PER_S  # a stamp this far ahead of the node's clock is refused
CLOCK_JUMP_NS = NS_PER_S  # an out-of-order stamp this far back is a clock jump
LOG_EVERY = 100

DUPLICATE, OUT_OF_ORDER, CLOCK_JUMP, FUTURE = "duplicate", "out_of_order", "clock_jump", "future"


class StampError(MessageError):
    """A message whose stamp does not fit the stream (duplicate, out of order, future)."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


def check_not_future(topic: str, t_ns: int, now_ns: int,
                     tolerance_ns: int = FUTURE_TOLERANCE_NS) -> int:
    """t_ns [ns] unless it is more than tolerance_ns after now_ns (the node's clock): then
    StampError (FUTURE). For streams whose order the consumer handles itself."""
    if t_ns > now_ns + tolerance_ns:
        raise StampError(FUTURE, f"{topic}: stamp {t_ns * 1e-9:.6f} s is ahead of the "
                                 f"clock ({now_ns * 1e-9:.6f} s)")
    return t_ns


class InputGuard:
    """Per-topic stamp order and the counts of dropped messages of one node.

    log: called with a line for the drops worth logging (a node's logger.warning).
    """

    def __init__(self, log: Callable[[str], None]) -> None:
        self._log = log
        self._last_ns: dict[str, int] = {}
        self.counts: Counter[tuple[str, str]] = Counter()
        self.last_dropped = ""
        self._reported_total = 0

    @property
    def total(self) -> int:
        """Messages dropped so far."""
        return sum(self.counts.values())

    def accept_stamp(self, topic: str, t_ns: int, now_ns: int | None = None,
                     tolerance_ns: int = FUTURE_TOLERANCE_NS) -> int:
        """t_ns [ns] if it continues the topic's stream (later than its last accepted stamp
        and at most tolerance_ns after now_ns, the node's clock, when given); it is then the
        topic's last accepted stamp. Raises StampError otherwise. A tight tolerance keeps a
        stamp from the future from masking the stream's next messages as out of order."""
        last = self._last_ns.get(topic)
        if last is not None and t_ns <= last:
            if t_ns == last:
                raise StampError(DUPLICATE, f"{topic}: duplicate stamp {t_ns * 1e-9:.6f} s")
            reason = CLOCK_JUMP if last - t_ns > CLOCK_JUMP_NS else OUT_OF_ORDER
            raise StampError(reason, f"{topic}: stamp {t_ns * 1e-9:.6f} s after "
                                     f"{last * 1e-9:.6f} s ({reason.replace('_', ' ')})")
        if now_ns is not None:
            check_not_future(topic, t_ns, now_ns, tolerance_ns)
        self._last_ns[topic] = t_ns
        return t_ns

    def drop(self, topic: str, error: MessageError) -> None:
        """Count the message of topic rejected with error (never used); log the first of
        each kind and every LOG_EVERY-th."""
        reason = getattr(error, "reason", "invalid")
        key = (topic, reason)
        self.counts[key] += 1
        self.last_dropped = str(error)
        n = self.counts[key]
        if n == 1 or n % LOG_EVERY == 0:
            self._log(f"dropped a message on {topic} ({n} of this kind so far): {error}")

    def drops_since_last_report(self) -> int:
        """Messages dropped since the previous call (the diagnostics period)."""
        total = self.total
        new, self._reported_total = total - self._reported_total, total
        return new

    def diagnostic_values(self) -> dict[str, object]:
        """The counts for /diagnostics (module docstring)."""
        values: dict[str, object] = {"dropped_messages": self.total}
        values.update({f"dropped {topic} {reason}": n
                       for (topic, reason), n in sorted(self.counts.items())})
        if self.last_dropped:
            values["last_dropped"] = self.last_dropped
        return values
