"""Following an MCAP file (or a ROS 2 bag folder's MCAP) while another process writes it, as
``tail -f`` does.

:class:`McapTail` reads the records appended since the last :meth:`McapTail.poll`: schemas,
channels and messages, at the top level or inside chunks (uncompressed, zstd or lz4), and keeps a
record that is not whole yet for the next poll. It ends at the data-end or footer record (the
writer closed the file). A record that cannot be one (an unknown kind, a length past any sane
size, a chunk that does not decompress) is a :class:`ringseg.online.records.StreamError`: the
records after it cannot be found, so the stream cannot go on.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

from ringseg.online.records import StreamError

MAGIC = b"\x89MCAP0\r\n"
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, DATA_END = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x0F
MAX_RECORD = 1 << 30  # bytes: a longer record is damage, not data
READ = 1 << 24        # bytes read per poll at most


@dataclass(frozen=True)
class RawMessage:
    """One message as written: its channel's topic and type, log time (ns) and CDR bytes."""

    topic: str
    msgtype: str
    log_time: int
    data: bytes


def _string(buf: memoryview, at: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, at)
    return bytes(buf[at + 4:at + 4 + n]).decode("utf-8", errors="replace"), at + 4 + n


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise ValueError(f"unknown chunk compression {compression!r}")


def mcap_of(path: str | Path) -> Path | None:
    """The MCAP file to follow: ``path`` itself, or the first ``*.mcap`` in a ROS 2 bag folder
    (None while the folder holds none yet). A folder of sqlite3 storage cannot be followed."""
    p = Path(path)
    if not p.is_dir():
        return p
    if any(p.glob("*.db3")):
        raise StreamError(p, "a ROS 2 bag folder with sqlite3 storage cannot be followed while it is "
                             "written (record with -s mcap, or give the folder once it is complete)")
    found = sorted(p.glob("*.mcap"))
    return found[0] if found else None


def is_complete(path: str | Path) -> bool:
    """Whether the recording at ``path`` is closed: an MCAP ending with its closing magic, a ROS 2
    bag folder with its metadata.yaml (written when the recorder closes it); any other file: yes."""
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").exists()
    if p.suffix.lower() != ".mcap" or not p.exists():
        return True
    size = p.stat().st_size
    if size < 2 * len(MAGIC):
        return False
    with p.open("rb") as fh:
        fh.seek(size - len(MAGIC))
        return fh.read() == MAGIC


class McapTail:
    """The messages of an MCAP being written, poll by poll (see the module doc).

    Attributes: ``ended`` (the writer closed the file), ``offset`` (bytes read so far),
    ``channels`` (id -> (topic, msgtype)).
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.offset = 0
        self.ended = False
        self.channels: dict[int, tuple[str, str]] = {}
        self._schemas: dict[int, str] = {}
        self._file: Path | None = None
        self._pending = b""
        self._error: StreamError | None = None

    @property
    def bytes_read(self) -> int:
        """Bytes read so far, whole records or not."""
        return self.offset + len(self._pending)

    def poll(self) -> list[RawMessage]:
        """The messages whole since the last poll (none while the file does not exist yet)."""
        if self._error is not None:
            raise self._error
        if self.ended:
            return []
        if self._file is None:
            self._file = mcap_of(self.path)
            if self._file is None or not self._file.exists():
                self._file = None
                return []
        with self._file.open("rb") as fh:
            fh.seek(self.offset + len(self._pending))
            data = self._pending + fh.read(READ)
        if self.offset == 0:
            if len(data) < len(MAGIC):
                self._pending = data
                return []
            if data[:len(MAGIC)] != MAGIC:
                raise StreamError(self._file, "not an MCAP file (it does not start with the MCAP magic)")
            data = data[len(MAGIC):]
            self.offset = len(MAGIC)
        out: list[RawMessage] = []
        try:
            used = self._records(memoryview(data), self.offset, out, top=True)
        except StreamError as exc:  # the messages before the damage first, the error at the next poll
            self._error = exc
            return out
        self.offset += used
        self._pending = bytes(data[used:])
        return out

    def _records(self, buf: memoryview, base: int, out: list[RawMessage], top: bool) -> int:
        at = 0
        while len(buf) - at >= 9 and not (top and self.ended):
            op = buf[at]
            (n,) = struct.unpack_from("<Q", buf, at + 1)
            if n > MAX_RECORD or op == 0 or (0x11 <= op < 0x80):
                raise StreamError(self._file, f"a record at byte {base + at} is not one (kind {op:#04x}, "
                                              f"{n} bytes): the file is damaged, the stream stops here")
            if len(buf) - at - 9 < n:
                if not top:
                    raise StreamError(self._file, f"a chunk's record at byte {base + at} runs past the chunk")
                break  # not whole yet: the writer is still writing it
            body = buf[at + 9:at + 9 + n]
            self._record(op, body, base + at, out)
            at += 9 + n
        return at

    def _record(self, op: int, body: memoryview, where: int, out: list[RawMessage]) -> None:
        try:
            if op == SCHEMA:
                (sid,) = struct.unpack_from("<H", body, 0)
                name, _ = _string(body, 2)
                self._schemas[sid] = name
            elif op == CHANNEL:
                cid, sid = struct.unpack_from("<HH", body, 0)
                topic, _ = _string(body, 4)
                self.channels[cid] = (topic, self._schemas.get(sid, ""))
            elif op == MESSAGE:
                cid, _, log_time = struct.unpack_from("<HIQ", body, 0)
                if cid in self.channels:
                    topic, msgtype = self.channels[cid]
                    out.append(RawMessage(topic, msgtype, log_time, bytes(body[22:])))
            elif op == CHUNK:
                _, _, size, _ = struct.unpack_from("<QQQI", body, 0)
                compression, at = _string(body, 28)
                (length,) = struct.unpack_from("<Q", body, at)
                inner = _decompress(bytes(body[at + 8:at + 8 + length]), compression, size)
                self._records(memoryview(inner), where, out, top=False)
            elif op in (DATA_END, FOOTER):
                self.ended = True
        except (struct.error, ValueError, ImportError, OSError) as exc:
            if isinstance(exc, StreamError):
                raise
            raise StreamError(self._file, f"the record at byte {where} does not decode "
                                          f"({type(exc).__name__}: {exc}): the stream stops here") from None
