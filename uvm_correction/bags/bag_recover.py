"""``bag_recover BAG [--output OUT]``: a complete bag from one whose recorder was killed.

A recorder killed with SIGKILL (or crashed) leaves an MCAP file without
summary and footer, maybe cut off inside a record, and no ``metadata.yaml``:
no rosbag2 reader opens the folder. Every chunk the recorder had closed is
intact on disk, though (see :mod:`uvm_correction.nodes.recorder`). This tool
reads the MCAP file(s) front to back with the ``mcap`` library's stream
reader, keeps every complete chunk and every message outside a chunk, and
stops at the first record that is cut off or fails its CRC. It writes the
messages into a complete bag: rosbag2 version 9, MCAP storage, with summary and
``metadata.yaml``. Each topic keeps its type, its message definition (the MCAP
schema) and the offered QoS profiles stored in the channel metadata
(``offered_qos_profiles``, YAML), so a replay uses the recorded QoS.

    bag_recover BAG                 # repair BAG in place
    bag_recover BAG --output OUT    # write the new bag OUT, leave BAG as it is

A repair in place needs BAG to be safe to change: it has no ``metadata.yaml``
(a bag that was closed cleanly is left alone), and no ``*.truncated`` file
stands in the way. The new bag is written beside BAG first. Then the original
MCAP files are renamed ``<file>.truncated`` and kept; delete them once the bag
is checked. The new MCAP file moves in, and ``metadata.yaml`` comes last, so
an interruption never leaves a folder that looks complete but is not.

Prints what each file held and the messages recovered per topic. Exit codes:
0 recovered (also a bag that lacked nothing); 2 BAG is not a bag (no MCAP
file, or a file that is not MCAP), OUT exists, or a repair in place is not safe.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import struct
import sys
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import MAGIC_SIZE, StreamReader, breakup_chunk
from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

EXIT_OK = 0
EXIT_NOT_RECOVERABLE = 2
MCAP_MAGIC = b"\x89MCAP0\r\n"
IDL_SEPARATOR = "=" * 80 + "\n"
RECOVERED_SUFFIX = ".truncated"


class RecoverError(Exception):
    """BAG is not a bag, or the output cannot be written safely."""


@dataclass
class FileScan:
    """What one MCAP file held, as far as it could be read."""

    path: Path
    size: int
    complete_chunks: int = 0
    messages: int = 0
    good_bytes: int = 0
    """End of the last complete record [bytes from the file start]."""
    stop_reason: str = ""
    """Why reading stopped before the footer; empty if the file was complete."""

    def describe(self) -> str:
        """One line for the user."""
        text = f"{self.path}: {self.complete_chunks} complete chunk(s), {self.messages} message(s)"
        if not self.stop_reason:
            return text + ", complete file"
        dropped = self.size - self.good_bytes
        return text + f"; {self.stop_reason} ({dropped} byte(s) after byte {self.good_bytes} dropped)"


@dataclass
class Recovery:
    """Result of :func:`recover`."""

    output: Path
    files: list[FileScan]
    counts: dict[str, int] = field(default_factory=dict)
    """Messages recovered per topic (topics without any message included)."""
    skipped: dict[str, str] = field(default_factory=dict)
    """Topics that could not be written, with the reason."""
    orphans: int = 0
    """Messages not written: their channel was never defined or could not be written."""


# --------------------------------------------------------------------------------------------
# Reading: the stream of complete records.
# --------------------------------------------------------------------------------------------


def _natural_key(path: Path) -> list[object]:
    """``bag_2.mcap`` before ``bag_10.mcap``, as rosbag2 numbers split files."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


def mcap_files(bag: Path) -> list[Path]:
    """The MCAP files of a bag folder, in recording order; RecoverError if it is not a bag."""
    if not bag.exists():
        raise RecoverError(f"{bag}: no such file or folder")
    if not bag.is_dir():
        raise RecoverError(f"{bag} is not a bag folder (a rosbag2 bag is a folder holding .mcap files)")
    files = sorted((p for p in bag.glob("*.mcap") if p.is_file()), key=_natural_key)
    if not files:
        hint = ""
        if (bag / "metadata.yaml").exists():
            hint = " (it has a metadata.yaml: another storage, such as sqlite3?)"
        raise RecoverError(f"{bag} is not an MCAP bag: no .mcap file in it{hint}")
    for path in files:
        with path.open("rb") as f:
            head = f.read(MAGIC_SIZE)
        if not MCAP_MAGIC.startswith(head):  # an empty or shorter file may be a recording cut off at once
            raise RecoverError(f"{path} is not an MCAP file (it does not start with the MCAP magic)")
    return files


def _chunk_records(chunk: Chunk) -> list[Schema | Channel | Message]:
    """The records of a complete chunk; ValueError if its data is short or corrupt."""
    if chunk.compression == "" and len(chunk.data) != chunk.uncompressed_size:
        raise ValueError(f"chunk holds {len(chunk.data)} of {chunk.uncompressed_size} bytes")
    records = breakup_chunk(chunk, validate_crc=True)
    return [r for r in records if isinstance(r, Schema | Channel | Message)]


def complete_records(f: BinaryIO, scan: FileScan) -> Iterator[Schema | Channel | Message]:
    """Schemas, channels and messages of ``f`` up to the first incomplete record.

    ``scan`` is updated as the file is read (chunks, messages, where and why
    reading stopped). A record cut off by the end of the file ends the stream
    (the usual state after SIGKILL); so does a record that fails its CRC or
    cannot be parsed, since nothing after it can be trusted.
    """
    if scan.size < MAGIC_SIZE:
        scan.stop_reason = "no complete record (the recorder wrote nothing to disk)"
        return
    records = StreamReader(f, emit_chunks=True, validate_crcs=True).records
    scan.good_bytes = MAGIC_SIZE
    while True:
        try:
            record = next(records)
        except StopIteration:
            return
        except (EndOfFile, struct.error):
            if scan.good_bytes == scan.size:
                scan.stop_reason = "ends after a complete record, without summary and footer"
            else:
                scan.stop_reason = "cut off inside a record"
            return
        except (McapError, ValueError, UnicodeDecodeError, MemoryError) as exc:
            scan.stop_reason = f"unreadable record ({exc})"
            return
        if isinstance(record, Chunk):
            try:
                inner = _chunk_records(record)
            except Exception as exc:  # any decoding failure: the chunk is not usable
                scan.stop_reason = f"unreadable chunk ({exc})"
                return
            scan.complete_chunks += 1
            for item in inner:
                scan.messages += isinstance(item, Message)
                yield item
        elif isinstance(record, Schema | Channel | Message):
            scan.messages += isinstance(record, Message)
            yield record
        scan.good_bytes = f.tell()
        if isinstance(record, Footer):
            scan.good_bytes = scan.size
            return


# --------------------------------------------------------------------------------------------
# Writing.
# --------------------------------------------------------------------------------------------


def _definition(schema: Schema) -> tuple[str, str]:
    """(message definition in rosbags' format, RIHS01 hash) from an MCAP schema; ValueError if unusable."""
    text = schema.data.decode()
    if not text.strip():
        raise ValueError("empty schema")
    if schema.encoding == "ros2msg":
        types = get_types_from_msg(text, schema.name)
    elif schema.encoding == "ros2idl":
        if not text.startswith(IDL_SEPARATOR + "IDL: "):
            text = f"{IDL_SEPARATOR}IDL: {schema.name}\n{text}"
        types = {}
        for block in text.split(IDL_SEPARATOR)[1:]:
            types.update(get_types_from_idl(block.split("\n", 1)[1]))
    else:
        raise ValueError(f"schema encoding {schema.encoding!r} is not a ROS 2 one")
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    return text, store.hash_rihs01(schema.name)


def _offered_qos(channel: Channel) -> list[Qos]:
    """The offered QoS profiles stored in the channel's metadata (none if unreadable)."""
    try:
        return parse_qos(channel.metadata.get("offered_qos_profiles", ""))
    except Exception:
        return []


class _BagBuilder:
    """Adds the channels of several MCAP files to one rosbags writer, one connection per topic identity."""

    def __init__(self, writer: Writer) -> None:
        self._writer = writer
        self._jazzy = get_typestore(Stores.ROS2_JAZZY)
        self._connections: dict[tuple[object, ...], Connection] = {}
        self.by_channel: dict[int, Connection] = {}
        self.counts: dict[str, int] = {}
        self.skipped: dict[str, str] = {}
        self.orphans = 0
        """Messages of channels never defined or not writable."""

    def start_file(self) -> None:
        """Channel and schema ids are per file."""
        self.by_channel = {}

    def add_channel(self, channel: Channel, schema: Schema | None) -> None:
        if channel.id in self.by_channel:
            return
        if schema is None:
            self.skipped[channel.topic] = f"channel {channel.id} has no schema: its message type is unknown"
            return
        key = (channel.topic, schema.name, channel.message_encoding, tuple(sorted(channel.metadata.items())))
        connection = self._connections.get(key)
        if connection is None:
            connection = self._new_connection(channel, schema)
            if connection is None:
                return
            self._connections[key] = connection
            self.counts.setdefault(channel.topic, 0)
        self.by_channel[channel.id] = connection

    def _new_connection(self, channel: Channel, schema: Schema) -> Connection | None:
        try:
            msgdef, rihs01 = _definition(schema)
        except Exception as exc:
            if schema.name not in self._jazzy.fielddefs:
                self.skipped[channel.topic] = f"schema {schema.name!r} unusable ({exc}) and not a Jazzy type"
                return None
            msgdef, _ = self._jazzy.generate_msgdef(schema.name, ros_version=2)
            rihs01 = self._jazzy.hash_rihs01(schema.name)
        return self._writer.add_connection(
            channel.topic,
            schema.name,
            msgdef=msgdef,
            rihs01=rihs01,
            serialization_format=channel.message_encoding or "cdr",
            offered_qos_profiles=_offered_qos(channel),
        )

    def write(self, message: Message) -> None:
        connection = self.by_channel.get(message.channel_id)
        if connection is None:
            self.orphans += 1
            return
        self._writer.write(connection, message.log_time, message.data)
        self.counts[connection.topic] += 1


def recover(bag: Path, output: Path) -> Recovery:
    """Write every complete record of ``bag``'s MCAP files into the new bag ``output``."""
    files = mcap_files(bag)
    if output.exists():
        raise RecoverError(f"output {output} exists already; choose a new folder")
    writer = Writer(output, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    builder = _BagBuilder(writer)
    scans: list[FileScan] = []
    try:
        for path in files:
            scan = FileScan(path, path.stat().st_size)
            scans.append(scan)
            builder.start_file()
            schemas: dict[int, Schema] = {}
            with path.open("rb") as f:
                for record in complete_records(f, scan):
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        builder.add_channel(record, schemas.get(record.schema_id))
                    else:
                        builder.write(record)
        writer.set_custom_data("recovered_from", str(bag.resolve()))
        writer.close()
    except BaseException:
        writer.abort()
        raise
    return Recovery(output, scans, dict(sorted(builder.counts.items())), builder.skipped, builder.orphans)


def _check_in_place(bag: Path) -> list[Path]:
    files = mcap_files(bag)
    if (bag / "metadata.yaml").exists():
        raise RecoverError(
            f"{bag} has a metadata.yaml: it is complete (closed cleanly or recovered already) and is "
            "not changed in place; use --output OUT to write a rewritten copy"
        )
    in_the_way = [f for f in files if f.with_name(f.name + RECOVERED_SUFFIX).exists()]
    if in_the_way:
        raise RecoverError(f"not repaired in place: {in_the_way[0]}{RECOVERED_SUFFIX} exists already")
    if not os.access(bag, os.W_OK) or not os.access(bag.parent, os.W_OK):
        raise RecoverError(f"not repaired in place: {bag} or its parent folder is not writable")
    return files


def recover_in_place(bag: Path) -> Recovery:
    """Repair ``bag`` in its own folder (see the module doc for when and how)."""
    files = _check_in_place(bag)
    staging = Path(tempfile.mkdtemp(prefix=f".{bag.name}.recover-", dir=bag.parent))
    staged = staging / bag.name
    try:
        result = recover(bag, staged)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)  # BAG itself is untouched so far
        raise
    for path in files:
        path.rename(path.with_name(path.name + RECOVERED_SUFFIX))
    for path in sorted(staged.glob("*.mcap")):
        path.rename(bag / path.name)
    (staged / "metadata.yaml").rename(bag / "metadata.yaml")
    staged.rmdir()
    staging.rmdir()
    for scan in result.files:
        scan.path = scan.path.with_name(scan.path.name + RECOVERED_SUFFIX)
    result.output = bag
    return result


# --------------------------------------------------------------------------------------------
# Command line.
# --------------------------------------------------------------------------------------------


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="bag_recover",
        description="Recover a rosbag2 MCAP bag whose recorder was killed: every complete chunk is kept.",
    )
    parser.add_argument("bag", type=Path, help="the bag folder (holding the .mcap file(s))")
    parser.add_argument(
        "--output",
        type=Path,
        default=None,
        help="write the recovered bag here (a new folder) and leave BAG unchanged; default: repair in place",
    )
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point ``bag_recover``; returns the exit code."""
    args = parse_args(argv)
    try:
        result = recover(args.bag, args.output) if args.output is not None else recover_in_place(args.bag)
    except RecoverError as exc:
        print(f"bag_recover: {exc}", file=sys.stderr)
        return EXIT_NOT_RECOVERABLE
    for scan in result.files:
        print(scan.describe())
    print(f"recovered bag: {result.output}")
    width = max([len(t) for t in result.counts] + [5])
    for topic, count in result.counts.items():
        print(f"  {topic:<{width}}  {count}")
    print(f"  {'total':<{width}}  {sum(result.counts.values())}")
    for topic, reason in result.skipped.items():
        print(f"  not recovered: {topic}: {reason}")
    if result.orphans:
        print(f"  not recovered: {result.orphans} message(s) of channels without a usable definition")
    if args.output is None:
        print(
            f"the original file(s) are kept as *.mcap{RECOVERED_SUFFIX}; delete them once the bag is checked"
        )
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
