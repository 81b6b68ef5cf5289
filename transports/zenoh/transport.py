"""The zenoh transport: the ``Transport`` interface over eclipse-zenoh 1.x.

Payloads are the codec's plain msgpack, readable by any zenoh client. Each
publisher carries an attachment ``sender id (8 bytes) + sequence (8 bytes, LE)``
so receivers can count what never arrived (sensor traffic dropped under
congestion, anything lost while a link was down) without touching the payload.

Zenoh callbacks run on zenoh's threads and only hand samples to the loop (see
``handoff``); decoding and handlers run on the loop thread. An arrival handler
(``subscribe_inline``) is the exception: decoded and called on zenoh's callback thread,
holding the loop's lock (``gate``), so that no hop to the loop comes between.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import os
import struct
import threading
import weakref
from collections.abc import Callable
from typing import Any

import anyio
import zenoh

from eica_async import (
    ClosedError,
    Codec,
    CodecError,
    Message,
    QoS,
    TransportError,
    TransportStats,
    get_logger,
)
from eica_async.lowlevel import Handler, PresenceHandler, intersects, qos_of

from .gate import WAIT_S, LoopGate
from .handoff import Handoff, Inbox
from .kind import ZenohKind
from .settings import LOWLATENCY_MAX_PAYLOAD, ZenohSettings

log = get_logger(__name__)

_CC, _PRIO = zenoh.CongestionControl, zenoh.Priority
# QoS class -> (priority, express, congestion control)
ZENOH_QOS: dict[QoS, tuple[zenoh.Priority, bool, zenoh.CongestionControl]] = {
    QoS.REFLEX: (_PRIO.REAL_TIME, True, _CC.BLOCK),
    QoS.CONTROL: (_PRIO.INTERACTIVE_HIGH, True, _CC.BLOCK),
    QoS.DEFAULT: (_PRIO.DATA, False, _CC.BLOCK),
    QoS.SENSOR: (_PRIO.DATA_LOW, False, _CC.DROP),
}
_MAX_TRACKED_SENDERS = 4096
_ATTACHMENT = struct.Struct("<8sQ")  # sender id, sequence number (see the module docstring)
_LOG_EVERY = 1000
# A "gone" is checked once more this long after it arrives (see `_recheck`); the query
# waits at most the timeout for replies (a cut link answers nothing).
_RECHECK_S = 0.25
_RECHECK_TIMEOUT_S = 2.0


class _Publisher:
    __slots__ = ("prefix", "pub", "qos", "seq")

    def __init__(self, pub: zenoh.Publisher, qos: QoS, prefix: bytes | None) -> None:
        self.pub, self.qos, self.prefix, self.seq = pub, qos, prefix, 0


class _Subscription:
    """A zenoh subscriber whose samples are decoded and delivered on the loop."""

    def __init__(self, owner: ZenohTransport, keyexpr: str, handler: Handler, inbox: Inbox,
                 ) -> None:
        self.owner, self.keyexpr, self.handler, self.inbox = owner, keyexpr, handler, inbox
        self.decode, self.stats = owner.codec.decode, owner.stats  # bound once: per-message path
        self.qos = inbox.qos or QoS.DEFAULT
        self.closed = False
        self.overflow = 0   # written only by the zenoh callback thread of this subscriber
        self.gaps = 0
        self.delivered = 0
        #: sender id -> [first, last, count] of sequence numbers seen (zenoh's thread only)
        self.seen: dict[bytes, list[int]] = {}
        self.zsub: Any = None

    def callback(self, track: bool) -> Callable[[zenoh.Sample], None]:
        """The function zenoh calls: count, append, maybe wake the loop, nothing else."""
        items, cap, handoff = self.inbox.items, self.inbox.capacity, self.inbox.handoff
        fixed_key = None if any(c in self.keyexpr for c in "*$") else self.keyexpr
        seen, unpack, append = self.seen, _ATTACHMENT.unpack, items.append
        # Inlined and struct-unpacked: this runs once per sample holding the GIL the
        # loop thread wants (1.0 -> 0.6 us per sample here, measured in-process).

        def on_sample(sample: zenoh.Sample) -> None:
            if self.closed:  # in flight past the undeclaration: it would only take a place
                return
            if track:
                att = sample.attachment
                if att is not None:
                    raw = att.to_bytes()
                    if len(raw) == 16:
                        sender, seq = unpack(raw)
                        span = seen.get(sender)
                        if span is not None and seq == span[1] + 1:  # the usual case
                            span[1] = seq
                            span[2] += 1
                        else:
                            self._track(sender, seq, span)
            if len(items) >= cap:
                self.overflow += 1
                handoff.dirty = True
                return
            append((self, fixed_key or str(sample.key_expr), sample.payload.to_bytes()))
            if not handoff.pending:
                handoff.wake()

        return on_sample

    def inline_callback(self, track: bool, gate: LoopGate) -> Callable[[zenoh.Sample], None]:
        """The function zenoh calls for an arrival handler: count, decode and handle here on
        zenoh's callback thread, holding the loop's lock; nothing is queued."""
        fixed_key = None if any(c in self.keyexpr for c in "*$") else self.keyexpr
        acquire, release, loop_thread = gate.lock.acquire, gate.lock.release, gate.loop_thread
        handoff = self.inbox.handoff

        def on_sample(sample: zenoh.Sample) -> None:
            if threading.get_ident() == loop_thread:  # never seen; the loop holds the lock
                self._arrived(track, sample, fixed_key, handoff)
                return
            while not acquire(timeout=WAIT_S):
                if self.closed:  # a close may wait for this thread: do not wait for the lock
                    return
            try:
                self._arrived(track, sample, fixed_key, handoff)
            finally:
                release()

        return on_sample

    def _arrived(self, track: bool, sample: zenoh.Sample, fixed_key: str | None,
                 handoff: Handoff) -> None:
        """One sample for an arrival handler, as the drain would deliver it (under the lock)."""
        if self.closed:
            return
        if track:
            att = sample.attachment
            raw = att.to_bytes() if att is not None else b""
            if len(raw) == 16:
                sender, seq = _ATTACHMENT.unpack(raw)
                gaps = self.gaps
                self._track(sender, seq, self.seen.get(sender))
                if self.gaps != gaps:  # no drain comes to publish the totals
                    self.owner._refresh_counts()
        key = fixed_key or str(sample.key_expr)
        try:
            self.deliver(key, sample.payload.to_bytes())
        except Exception:  # a handler's bug must not stall the transport (as in the drain)
            handoff.handler_errors += 1
            log.exception("handler failed", key=key)

    def _track(self, sender: bytes, seq: int, span: list[int] | None) -> None:
        """A sender's first sample, a gap, or a reordered one (zenoh's thread only; the
        arrival path sends every sample here)."""
        seen = self.seen
        if span is None:
            if len(seen) >= _MAX_TRACKED_SENDERS:
                seen.clear()
            seen[sender] = [seq, seq, 1]
            return
        last = span[1]
        span[1] = seq
        span[2] += 1
        if seq > last + 1:
            self.gaps += seq - last - 1
            self.inbox.handoff.dirty = True

    def deliver(self, key: str, payload: Any) -> None:
        if self.closed:
            return
        try:
            msg = self.decode(payload)
        except CodecError as exc:
            self.owner._reject(key, exc)
            return
        self.handler(key, msg)
        self.delivered += 1
        self.stats.delivered += 1

    def close(self) -> None:
        self.owner._close_subscription(self)


class _Token:
    def __init__(self, token: zenoh.LivelinessToken) -> None:
        self._token: zenoh.LivelinessToken | None = token

    def close(self) -> None:
        token, self._token = self._token, None
        if token is not None:
            _undeclare(token)

    def forget(self) -> None:
        """Let go of the token, its session closed (nothing to undeclare)."""
        self._token = None


class _Watch:
    """A liveliness subscriber; reports each appearance and disappearance once."""

    def __init__(self, owner: ZenohTransport, keyexpr: str, handler: PresenceHandler) -> None:
        self.owner, self.keyexpr, self.handler = owner, keyexpr, handler
        self.alive: set[str] = set()
        self.closed = False
        self.overflow = 0
        self.rechecks = 0  # liveliness queries after a "gone" that have ended
        self.zsub: Any = None

    def _hand_over(self) -> Callable[[str, bool], None]:
        """Queue ``(key, alive)`` for the loop (zenoh's threads: count, append, maybe wake)."""
        inbox = self.owner._handoff.presence
        items, cap, handoff = inbox.items, inbox.capacity, inbox.handoff

        def hand_over(key: str, alive: bool) -> None:
            if len(items) >= cap:
                self.overflow += 1
                handoff.dirty = True
                return
            items.append((self, key, alive))
            if not handoff.pending:
                handoff.wake()

        return hand_over

    def callback(self) -> Callable[[zenoh.Sample], None]:
        hand_over, put = self._hand_over(), zenoh.SampleKind.PUT

        def on_liveliness(sample: zenoh.Sample) -> None:
            hand_over(str(sample.key_expr), sample.kind == put)

        return on_liveliness

    def reply_handler(self) -> zenoh.handlers.Callback[zenoh.Reply]:
        """Replies to a liveliness query, handed over like the subscriber's samples; the
        query's end is counted (``rechecks``)."""
        hand_over = self._hand_over()

        def on_reply(reply: zenoh.Reply) -> None:
            sample = reply.ok
            if sample is not None:
                hand_over(str(sample.key_expr), True)

        def on_done() -> None:
            self.rechecks += 1

        return zenoh.handlers.Callback(on_reply, on_done)

    def deliver(self, key: str, alive: Any) -> None:
        if self.closed or (key in self.alive) == alive:
            return
        if alive:
            self.alive.add(key)
        else:
            self.alive.discard(key)
            if self.zsub is not None:  # watches fed by the tracker follow its view
                self.owner._recheck(self, key)
        self.handler(key, bool(alive))

    def close(self) -> None:
        self.owner._close_watch(self)


class ZenohTransport(ZenohKind):
    """Publish/subscribe and presence over one zenoh session per node (its settings table,
    endpoints and router: ``ZenohKind``)."""

    def __init__(self, settings: ZenohSettings, codec: Codec) -> None:
        self.settings, self.codec = settings, codec
        self.stats = TransportStats()
        self._handoff = Handoff(settings.handoff, settings.drain_batch)
        self._handoff.on_counts = self._refresh_counts
        self._session: zenoh.Session | None = None
        self._publishers: dict[str, _Publisher] = {}
        self._subs: list[_Subscription] = []
        self._watches: list[_Watch] = []
        self._local_watches: list[_Watch] = []  # fed by the tracker
        self._tokens: list[_Token] = []
        self._tracker: _Watch | None = None
        self._sender_id = os.urandom(6)
        #: bytes: zenoh's low-latency transport resets the link on a longer frame
        self._max_payload = LOWLATENCY_MAX_PAYLOAD if settings.lowlatency else None
        self._closed = False
        #: the loop's lock, taken when the first arrival handler subscribes (None: not yet;
        #: False: this loop cannot be gated, arrival handlers run on the loop)
        self._gate: LoopGate | bool | None = None
        #: counters and accounting as they stood when the transport closed
        self._final: tuple[dict[str, int], dict[str, Any]] | None = None

    # --- lifecycle -------------------------------------------------------------
    async def start(self) -> None:
        if self._closed:
            raise ClosedError("transport closed")
        if self._session is not None:
            return
        self._handoff.bind(asyncio.get_running_loop())
        runtime_defaults()
        config = self.settings.to_zenoh_config()
        log.info("zenoh session opening", mode=self.settings.mode,
                 connect=list(self.settings.connect))
        try:
            # Opening may wait for a connection (client mode; for ever with a connect
            # timeout of -1): keep the loop free, and let a stop signal leave it waiting.
            self._session = await in_daemon_thread(functools.partial(zenoh.open, config),
                                                   _close_abandoned)
        except zenoh.ZError as exc:
            raise TransportError(f"cannot open zenoh session: {exc}") from exc
        except BaseException as exc:
            if type(exc).__name__ != "PanicException":  # cancelled, interrupted: as it is
                raise
            # zenoh-python turns a Rust panic into a BaseException: one line instead
            runtime = os.environ.get("ZENOH_RUNTIME")
            hint = f" (is ZENOH_RUNTIME={runtime!r} right?)" if runtime is not None else ""
            raise TransportError(f"zenoh failed to open a session: {exc}{hint}") from exc
        _close_at_exit(weakref.ref(self))
        self._tracker = self._declare_watch(self.settings.presence_keyexpr, self._on_presence)
        log.info("zenoh session open", zid=str(self._session.zid()), mode=self.settings.mode,
                 listen=list(self.settings.listen), connect=list(self.settings.connect))

    async def aclose(self) -> None:
        if self._closed:
            return
        self._closed = True
        session, self._session = self._session, None
        for sub in self._subs:
            sub.closed = True
        for watch in (*self._watches, *self._local_watches):
            watch.closed = True
        self._final = (self.counters(), self.accounting())
        if session is not None:
            # Shielded: a node shutting down on Ctrl-C is being cancelled, and a
            # session left open can keep the process from exiting. Bounded: a close that
            # hangs (a link that never answers) must not hold the stop for ever.
            with anyio.move_on_after(CLOSE_S, shield=True):
                await in_daemon_thread(session.close, None)
        self._handoff.unbind()
        if isinstance(self._gate, LoopGate):
            self._gate.release()
        self._gate = None
        # zenoh's objects die here, on the loop's thread, rather than in a garbage
        # collection on any thread (callers and the tracker refer back to the transport)
        for sub in self._subs:
            sub.zsub = None
        for watch in self._watches:
            watch.zsub = None
        for token in self._tokens:
            token.forget()
        self._publishers.clear()
        self._subs.clear()
        self._watches.clear()
        self._local_watches.clear()
        self._tokens.clear()

    def _close_now(self) -> None:
        """Close the session synchronously (the interpreter is exiting)."""
        self._closed = True
        for sub in self._subs:
            sub.closed = True
        if isinstance(self._gate, LoopGate):
            self._gate.release_at_exit()
        session, self._session = self._session, None
        if session is not None:
            session.close()  # type: ignore[no-untyped-call]

    def _require_open(self) -> None:
        self.session  # noqa: B018 - raises when closed or not started

    @property
    def session(self) -> zenoh.Session:
        if self._closed:
            raise ClosedError("transport closed")
        if self._session is None:
            raise TransportError("transport not started (call `await start()` first)")
        return self._session

    # --- publishing ------------------------------------------------------------
    def publish(self, key: str, msg: Message, qos: QoS = QoS.DEFAULT) -> None:
        entry = self._publishers.get(key)
        if entry is None or entry.qos is not qos:
            entry = self._declare_publisher(key, qos)
        self._put(entry, self.codec.encode(msg))

    def publish_bytes(self, key: str, payload: bytes, qos: QoS | None = None) -> None:
        """Put a payload that is already encoded (recorders replaying a log)."""
        qos = qos_of(key) if qos is None else qos
        entry = self._publishers.get(key)
        if entry is None or entry.qos is not qos:
            entry = self._declare_publisher(key, qos)
        self._put(entry, payload)

    def has_subscribers(self, key: str, qos: QoS | None = None) -> bool:
        """Whether zenoh knows of a subscriber for ``key`` (declares its publisher)."""
        qos = qos_of(key) if qos is None else qos
        entry = self._publishers.get(key)
        if entry is None or entry.qos is not qos:
            entry = self._declare_publisher(key, qos)
        try:
            return bool(entry.pub.matching_status)
        except zenoh.ZError as exc:
            raise TransportError(f"matching status of {key!r}: {exc}") from exc

    def _put(self, entry: _Publisher, payload: bytes) -> None:
        if self._max_payload is not None and len(payload) > self._max_payload:
            raise TransportError(
                f"publish on {entry.pub.key_expr}: {len(payload)} bytes, more than the "
                f"{self._max_payload} a node with [transport.zenoh] lowlatency = true sends "
                "(zenoh's low-latency transport does not fragment)")
        try:
            if entry.prefix is None:
                entry.pub.put(payload)
            else:
                entry.seq += 1
                entry.pub.put(payload, attachment=entry.prefix + entry.seq.to_bytes(8, "little"))
        except zenoh.ZError as exc:
            raise TransportError(f"publish on {entry.pub.key_expr}: {exc}") from exc
        self.stats.published += 1

    def _declare_publisher(self, key: str, qos: QoS) -> _Publisher:
        priority, express, congestion = ZENOH_QOS[qos]
        try:
            pub = self.session.declare_publisher(
                key, priority=priority, express=express, congestion_control=congestion)
        except zenoh.ZError as exc:
            raise TransportError(f"cannot publish on {key!r}: {exc}") from exc
        old = self._publishers.get(key)
        if old is not None:
            _undeclare(old.pub)
        # Sender id = this transport (6 bytes) + this publisher (2 bytes).
        prefix = (self._sender_id + (len(self._publishers) & 0xFFFF).to_bytes(2, "little")
                  if self.settings.sequence_numbers else None)
        entry = self._publishers[key] = _Publisher(pub, qos, prefix)
        return entry

    # --- subscribing -----------------------------------------------------------
    def subscribe(self, keyexpr: str, handler: Handler) -> _Subscription:
        session = self.session
        sub = _Subscription(self, keyexpr, handler, self._handoff.inboxes[qos_of(keyexpr)])
        try:
            sub.zsub = session.declare_subscriber(
                keyexpr, sub.callback(self.settings.sequence_numbers))
        except zenoh.ZError as exc:
            raise TransportError(f"cannot subscribe to {keyexpr!r}: {exc}") from exc
        self._subs.append(sub)
        return sub

    def subscribe_inline(self, keyexpr: str, handler: Handler) -> _Subscription:
        """Like ``subscribe``, but ``handler`` runs on zenoh's callback thread as each sample
        arrives, holding the loop's lock (``gate``): never beside the loop's own work. Where
        the loop cannot be gated it runs on the loop, as ``subscribe``'s."""
        session = self.session
        if self._gate is None:
            try:
                loop = asyncio.get_running_loop()
            except RuntimeError:  # not on a loop: nothing to gate
                return self.subscribe(keyexpr, handler)
            self._gate = LoopGate.of(loop) or False
        if not isinstance(self._gate, LoopGate):
            return self.subscribe(keyexpr, handler)
        sub = _Subscription(self, keyexpr, handler, self._handoff.inboxes[qos_of(keyexpr)])
        try:
            sub.zsub = session.declare_subscriber(
                keyexpr, sub.inline_callback(self.settings.sequence_numbers, self._gate))
        except zenoh.ZError as exc:
            raise TransportError(f"cannot subscribe to {keyexpr!r}: {exc}") from exc
        self._subs.append(sub)
        return sub

    def _close_subscription(self, sub: _Subscription) -> None:
        if sub.closed:
            return
        sub.closed = True
        if sub.zsub is not None:
            _undeclare(sub.zsub)
        self._refresh_counts()

    def _reject(self, key: str, exc: CodecError) -> None:
        self.stats.rejected += 1
        n = self.stats.rejected
        if n <= 10 or n % _LOG_EVERY == 0:
            log.warning("rejected payload", key=key, error=str(exc), rejected=n)

    # --- presence --------------------------------------------------------------
    def declare_presence(self, name: str) -> _Token:
        try:
            token = _Token(self.session.liveliness().declare_token(name))
        except zenoh.ZError as exc:
            raise TransportError(f"cannot declare presence {name!r}: {exc}") from exc
        self._tokens.append(token)
        return token

    def watch_presence(self, keyexpr: str, handler: PresenceHandler) -> _Watch:
        """Report presences under ``keyexpr``: those alive now at once, then each change.

        Within ``settings.presence_keyexpr`` the node's one liveliness subscriber
        feeds every watch (so ``peers()`` and watches agree); elsewhere a watch
        declares its own.
        """
        self._require_open()
        try:
            included = zenoh.KeyExpr(self.settings.presence_keyexpr).includes(keyexpr)
        except zenoh.ZError as exc:
            raise TransportError(f"cannot watch presence {keyexpr!r}: {exc}") from exc
        if not included or self._tracker is None:
            return self._declare_watch(keyexpr, handler)
        watch = _Watch(self, keyexpr, handler)
        self._local_watches.append(watch)
        for name in sorted(self.peers(keyexpr)):
            watch.deliver(name, True)
        return watch

    def _on_presence(self, name: str, alive: bool) -> None:
        for watch in self._local_watches:
            if intersects(watch.keyexpr, name):
                watch.deliver(name, alive)

    def _declare_watch(self, keyexpr: str, handler: PresenceHandler) -> _Watch:
        watch = _Watch(self, keyexpr, handler)
        try:
            watch.zsub = self.session.liveliness().declare_subscriber(
                keyexpr, watch.callback(), history=True)
        except zenoh.ZError as exc:
            raise TransportError(f"cannot watch presence {keyexpr!r}: {exc}") from exc
        self._watches.append(watch)
        return watch

    def _recheck(self, watch: _Watch, key: str) -> None:
        """Ask zenoh again, a little after a "gone", whether ``key`` is alive: across a cut
        link zenoh has delivered an old token's late "gone" after the new token's "alive"
        (same key), which no later event undoes. A token still there is reported again."""
        asyncio.get_running_loop().call_later(_RECHECK_S, self._query_presence, watch, key)

    def _query_presence(self, watch: _Watch, key: str) -> None:
        if watch.closed or self._session is None or key in watch.alive:
            return
        try:
            self._session.liveliness().get(key, watch.reply_handler(), timeout=_RECHECK_TIMEOUT_S)
        except zenoh.ZError as exc:
            log.warning("cannot query liveliness", key=key, error=str(exc))

    def _close_watch(self, watch: _Watch) -> None:
        if watch.closed:
            return
        watch.closed = True
        if watch in self._local_watches:
            self._local_watches.remove(watch)
        if watch.zsub is not None:
            _undeclare(watch.zsub)

    def peers(self, keyexpr: str) -> set[str]:
        """Presences matching ``keyexpr`` within ``settings.presence_keyexpr``."""
        if self._tracker is None:
            return set()
        return {name for name in self._tracker.alive if intersects(keyexpr, name)}

    # --- counters --------------------------------------------------------------
    def _refresh_counts(self) -> None:
        self.stats.handoff_overflow = sum(s.overflow for s in self._subs)
        self.stats.dropped = sum(s.gaps for s in self._subs)

    def counters(self) -> dict[str, int]:
        """Every counter, for ``eica status``: totals, then per QoS class (final once closed)."""
        if self._final is not None:
            return dict(self._final[0])
        self._refresh_counts()
        out = {
            "published": self.stats.published, "delivered": self.stats.delivered,
            "rejected": self.stats.rejected, "dropped": self.stats.dropped,
            "handoff_overflow": self.stats.handoff_overflow,
            "presence_overflow": sum(w.overflow for w in self._watches),
            "presence_rechecks": sum(w.rechecks for w in self._watches),
            "handler_errors": self._handoff.handler_errors,
            "wakeups": self._handoff.wakeups,
            "publishers": len(self._publishers), "subscriptions": len(self._subs),
        }
        for qos in QoS:
            subs = [s for s in self._subs if s.qos is qos]
            out[f"handoff_overflow_{qos.value}"] = sum(s.overflow for s in subs)
            out[f"dropped_{qos.value}"] = sum(s.gaps for s in subs)
        return out

    def accounting(self) -> dict[str, Any]:
        """Per key: what each publisher sent, what each subscription got or missed.

        With sequence numbers on, a subscription accounts for every message in
        ``[first, last]`` of each sender: ``delivered + gaps + overflow + rejected``
        (rejected counted per transport) covers the span, so nothing is lost silently.
        Once closed: as it stood at the close.
        """
        if self._final is not None:
            return self._final[1]
        subs: dict[str, Any] = {}
        for sub in self._subs:
            entry = subs.setdefault(sub.keyexpr, [])
            entry.append({
                "delivered": sub.delivered, "gaps": sub.gaps, "overflow": sub.overflow,
                "senders": {s.hex(): list(span) for s, span in list(sub.seen.items())},
            })
        return {
            "published": {k: {"sender": p.prefix.hex() if p.prefix else None, "seq": p.seq}
                          for k, p in self._publishers.items()},
            "subscriptions": subs,
        }


#: how long a stopping node waits for its session to close before it goes on without
CLOSE_S = 5.0

#: zenoh's thread pools for a node or router (``ZENOH_RUNTIME``, read once per process when
#: its first session opens): four receiving workers instead of zenoh's two. Closing a TCP
#: link that still holds unsent data blocks its worker for up to 10 s (zenoh sets SO_LINGER
#: to 10 s), so each peer lost with a host holds one worker; with four, a node goes on
#: receiving from the others while up to three links die at once (decision 0145). The
#: ``net`` pool, whose reactor watches the links' sockets, is handed over to those workers:
#: a sample is then read by the worker the socket woke, not passed from ``net-0`` to an rx
#: worker, one thread wake-up fewer per arrival (decision 0225). A ``ZENOH_RUNTIME`` in the
#: environment is kept as it is.
ZENOH_RUNTIME_DEFAULT = "(rx: (worker_threads: 4), net: (handover: rx))"


def runtime_defaults() -> None:
    """Set eica's ``ZENOH_RUNTIME`` unless the user has set one (before zenoh reads it), and
    let ``RUST_LOG`` (e.g. ``zenoh=debug``) turn on zenoh's own log on standard output."""
    os.environ.setdefault("ZENOH_RUNTIME", ZENOH_RUNTIME_DEFAULT)
    if os.environ.get("RUST_LOG"):
        zenoh.try_init_log_from_env()  # type: ignore[no-untyped-call]


def _close_abandoned(session: Any) -> None:
    with contextlib.suppress(Exception):
        session.close()


async def in_daemon_thread(fn: Callable[[], Any],
                           abandoned: Callable[[Any], None] | None) -> Any:
    """``fn()`` in a daemon thread of its own; cancelling the caller leaves it behind.

    ``anyio.to_thread.run_sync`` cannot be left (its thread is not abandoned by default)
    and its threads are joined at the interpreter's exit: a node whose ``zenoh.open``
    waited for a router that never came could then stop neither on SIGTERM nor when its
    parent died. A result that arrives after the caller left goes to ``abandoned``
    (a session opened too late is closed).

    The thread lets go of ``fn`` and of its result before it hands the result over, so the
    last reference to a session dies on the caller's thread: dropping one releases the GIL
    (zenoh-python's close), and a daemon thread that takes it back while the interpreter
    finalizes aborts the process (decision 0226)."""
    loop = asyncio.get_running_loop()
    fut: asyncio.Future[Any] = loop.create_future()
    # In lists the thread empties (job) or the loop does (waiting, outcome): the thread's
    # frames and closures keep nothing that leads to fn, the future or the result.
    job, waiting = [fn], [fut]

    def settle(outcome: list[Any]) -> None:  # on the loop thread
        ok, value = outcome
        outcome.clear()
        fut = waiting.pop()
        if fut.done():  # the caller left
            if ok and abandoned is not None:
                threading.Thread(target=abandoned, args=(value,), daemon=True).start()
        elif ok:
            fut.set_result(value)
        else:
            fut.set_exception(value)

    def work() -> None:
        call = job.pop()
        outcome: list[Any]
        try:
            outcome = [True, call()]
        except BaseException as exc:  # a Rust panic too: the caller must not wait for ever
            outcome = [False, exc]
        del call
        try:
            loop.call_soon_threadsafe(settle, outcome)
        except RuntimeError:  # the loop has closed: nobody will take the result
            ok, value = outcome
            if ok and abandoned is not None:
                abandoned(value)

    threading.Thread(target=work, daemon=True, name=f"zenoh-{getattr(fn, '__name__', 'call')}"
                     ).start()
    return await fut


def _close_at_exit(ref: weakref.ReferenceType[ZenohTransport]) -> None:
    """Close a forgotten session before the interpreter joins its threads.

    zenoh-python runs Python callbacks on non-daemon threads that live as long
    as the session; the interpreter joins those threads *before* ``atexit``
    handlers run, so a process that never closed its session hangs at exit.
    ``threading._register_atexit`` hooks run before that join (concurrent.futures
    relies on the same hook).
    """

    def close() -> None:
        transport = ref()
        if transport is not None:
            transport._close_now()

    threading._register_atexit(close)  # type: ignore[attr-defined]


def _undeclare(entity: Any) -> None:
    try:
        entity.undeclare()
    except zenoh.ZError as exc:  # already gone with its session: nothing to release
        log.debug("undeclare failed", error=str(exc))
