"""Read a run log back: every message decoded, by topic, even from a truncated file.

A file whose writer was killed (SIGKILL, power cut) has no summary and no
footer, and its last chunk may be cut short or still carry the placeholder
length the writer fills in when the chunk is finished. :func:`read_run`
therefore reads the records in one forward pass (``mcap``'s
:class:`~mcap.stream_reader.StreamReader`, the streaming reader that never
seeks to the footer, with CRC checks) and stops cleanly at the first incomplete
record: every complete chunk is read, i.e. every episode the recorder flushed.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple

from mcap.decoder import DecoderFactory
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory


class LoggedMessage(NamedTuple):
    """One decoded message: its MCAP ``log_time`` (ns) and its content.

    ``message`` is a protobuf message (``foxglove.CompressedImage``, ...) on the
    Foxglove-typed topics and a dict on the JSON topics.
    """

    log_time: int
    message: Any


class RunLog(dict):
    """The messages of a run log by topic (``dict[str, list[LoggedMessage]]``, in file order).

    Attributes
    ----------
    metadata : dict of str to dict of str to str
        The MCAP metadata records by name (``"config"``, ``"recording"``).
    complete : bool
        Whether the file ended with its footer (the recorder was closed). False
        for a file cut short; everything before the cut is still here.
    sizes : dict of str to list of int
        Each message's data in bytes (before the chunks' compression), by topic, in the
        order of the messages.
    """

    def __init__(self, messages: dict[str, list[LoggedMessage]], metadata: dict, complete: bool,
                 sizes: dict[str, list[int]] | None = None):
        super().__init__(messages)
        self.metadata = metadata
        self.complete = complete
        self.sizes = sizes or {}

    def messages(self, topic: str) -> list[Any]:
        """The decoded messages of ``topic`` without their times (empty if the topic is absent)."""
        return [logged.message for logged in self.get(topic, ())]


class JsonDecoderFactory(DecoderFactory):
    """Decodes JSON channels (the SDK's ``foxglove.Channel`` with a JSON schema) to dicts."""

    def decoder_for(
        self, message_encoding: str, schema: Schema | None
    ) -> Callable[[bytes], Any] | None:
        if message_encoding != "json":
            return None
        return json.loads


class _WholeReads:
    """A binary file whose ``read(n)`` returns ``n`` bytes or raises :class:`EndOfFile`.

    ``mcap``'s stream reader checks only for an empty read; a record cut inside
    a length field or a chunk would otherwise be parsed from short data.
    """

    def __init__(self, stream: BinaryIO):
        self._stream = stream

    def read(self, size: int) -> bytes:
        data = self._stream.read(size)
        if len(data) < size:
            raise EndOfFile(f"the file ends {size - len(data)} bytes into a record")
        return data


def read_run(path: str | Path, topics: Iterable[str] | None = None) -> RunLog:
    """Decode every message of the run log at ``path`` (or only those of ``topics``).

    Tolerates a file cut anywhere (no footer, a partial last chunk): reading
    stops at the first incomplete record and :attr:`RunLog.complete` is False.

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist.
    ValueError
        When ``path`` is not an MCAP file at all, or a channel uses an encoding
        neither protobuf nor JSON.
    """
    wanted = None if topics is None else set(topics)
    factories = (ProtobufDecoderFactory(), JsonDecoderFactory())
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, Callable[[bytes], Any]] = {}
    messages: dict[str, list[LoggedMessage]] = {}
    metadata: dict[str, dict[str, str]] = {}
    sizes: dict[str, list[int]] = {}
    complete = False
    with open(path, "rb") as stream:
        if stream.read(8) != b"\x89MCAP0\r\n":
            raise ValueError(f"{str(path)!r} is not an MCAP file (bad magic bytes)")
        stream.seek(0)
        try:
            for record in StreamReader(_WholeReads(stream), validate_crcs=True).records:
                if isinstance(record, Message):
                    channel = channels[record.channel_id]
                    if wanted is not None and channel.topic not in wanted:
                        continue
                    decoder = decoders.get(record.channel_id)
                    if decoder is None:
                        decoder = _decoder(factories, channel, schemas.get(channel.schema_id))
                        decoders[record.channel_id] = decoder
                    messages.setdefault(channel.topic, []).append(
                        LoggedMessage(record.log_time, decoder(record.data))
                    )
                    sizes.setdefault(channel.topic, []).append(len(record.data))
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    complete = True
        except (McapError, CRCValidationError):
            # The file was cut short (killed writer): keep everything read so far. A chunk the
            # writer had not finished still has its placeholder length and stops reading too.
            complete = False
    return RunLog(messages, metadata, complete, sizes)


def _decoder(factories, channel: Channel, schema: Schema | None) -> Callable[[bytes], Any]:
    for factory in factories:
        decoder = factory.decoder_for(channel.message_encoding, schema)
        if decoder is not None:
            return decoder
    raise ValueError(
        f"no decoder for topic {channel.topic!r} with message encoding "
        f"{channel.message_encoding!r}; run logs use protobuf and JSON only"
    )
