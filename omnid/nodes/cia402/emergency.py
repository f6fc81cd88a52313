"""Active errors of one node: error register 0x1001, history 0x1003, error code 0x603F, EMCY."""

from __future__ import annotations

from collections import deque

from omnid.protocol.canopen.emcy import REGISTER_BIT, EmcyCode, ErrorRegister, emcy

HISTORY_LENGTH = 8


class Errors:
    """What is wrong now, what went wrong before, and the EMCY data to announce it."""

    def __init__(self) -> None:
        #: code -> cause text (any code: an injected EMCY may carry one omnid does not name)
        self.active: dict[EmcyCode | int, str] = {}
        self.history: list[int] = []  #: 0x1003 sub1.. (newest first)
        self.last_code = 0

    @property
    def register(self) -> int:
        """0x1001: generic bit plus the bit of each active code."""
        if not self.active:
            return 0
        bits = ErrorRegister.GENERIC
        for code in self.active:
            bits |= REGISTER_BIT.get(code, ErrorRegister.GENERIC)  # type: ignore[arg-type]
        return int(bits)

    @property
    def error_code(self) -> int:
        """0x603F: the code of the newest active error, 0 when none."""
        return self.last_code if self.last_code in self.active else 0

    def raise_(self, code: EmcyCode | int, cause: str) -> bytes | None:
        """Record ``code``; the EMCY data when it is new, else None."""
        if code in self.active:
            return None
        self.active[code] = cause
        self.last_code = int(code)
        self.history.insert(0, int(code))
        del self.history[HISTORY_LENGTH:]
        return emcy(code, self.register)

    def clear(self, code: EmcyCode | int) -> bytes | None:
        """Drop ``code``; the "error reset" EMCY (code 0, remaining register) if it was active."""
        if self.active.pop(code, None) is None:
            return None
        return emcy(EmcyCode.NO_ERROR, self.register)

    def clear_history(self) -> None:
        """0 written to 0x1003 sub0."""
        self.history.clear()

    def history_entry(self, sub: int) -> int:
        """0x1003 sub ``sub`` (1 = newest); 0 past the end."""
        return self.history[sub - 1] if 0 < sub <= len(self.history) else 0


class EmcyProducer:
    """EMCY frames no closer together than the inhibit time 0x1015 (CiA 301); later ones wait.

    An EMCY due within the inhibit time of the previous one is delayed, not lost (up to
    ``max_waiting``; beyond that the oldest waiting one is dropped and counted).
    """

    def __init__(self, max_waiting: int = 16) -> None:
        self.waiting: deque[bytes] = deque(maxlen=max_waiting)
        self.next_s = float("-inf")  #: earliest time of the next EMCY
        self.dropped = 0

    def offer(self, data: bytes) -> None:
        """Queue ``data``; :meth:`release` hands it out when its time has come."""
        if len(self.waiting) == self.waiting.maxlen:
            self.dropped += 1
        self.waiting.append(data)

    def release(self, t_s: float, inhibit_s: float) -> list[bytes]:
        """The EMCYs to send at ``t_s``: all waiting without an inhibit time, else at most one."""
        out = []
        while self.waiting and t_s >= self.next_s - 1e-9:
            out.append(self.waiting.popleft())
            self.next_s = t_s + inhibit_s
        return out

    def reset(self) -> None:
        """Forget waiting EMCYs and the last send time (NMT reset)."""
        self.waiting.clear()
        self.next_s = float("-inf")
