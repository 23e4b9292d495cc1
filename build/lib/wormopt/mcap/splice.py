"""Splice time ranges of several MCAP files into one: the logs of one run's successive lives."""

from __future__ import annotations

import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from mcap.reader import make_reader

from wormopt.mcap.recover import recover
from wormopt.mcap.writer import start_writer


@contextmanager
def complete(path: Path) -> Iterator[Path]:
    """``path`` itself, or for a ``.part`` its readable prefix as a complete temporary file."""
    if path.suffix != ".part":
        yield path
        return
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        yield recover(path, Path(tmp) / "complete.mcap").path


def splice(sources: Sequence[tuple[Path, float, float]], target: Path) -> Path:
    """Write the messages of each ``(path, low_ns, high_ns)`` with ``low < log time <= high``, in file order,
    into ``target`` (atomically: a temporary file renamed). Schemas and channels are copied as they are,
    whatever their encoding; metadata and attachments come from the last source. ``.part`` sources are
    read up to their last complete chunk."""
    tmp = target.with_name(target.name + ".splice.tmp")
    try:
        with open(tmp, "wb") as out:
            writer = start_writer(out)
            schemas: dict[tuple[str, str, bytes], int] = {}
            channels: dict[tuple[str, str, int], int] = {}
            for i, (source, low, high) in enumerate(sources):
                with complete(source) as path, open(path, "rb") as f:
                    reader = make_reader(f)
                    if i == len(sources) - 1:
                        for meta in reader.iter_metadata():
                            writer.add_metadata(meta.name, meta.metadata)
                        for a in reader.iter_attachments():
                            writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
                    for schema, channel, message in reader.iter_messages(log_time_order=False):
                        if not low < message.log_time <= high:
                            continue
                        skey = (schema.name, schema.encoding, schema.data) if schema else ("", "", b"")
                        if skey not in schemas:
                            schemas[skey] = writer.register_schema(*skey) if schema else 0
                        ckey = (channel.topic, channel.message_encoding, schemas[skey])
                        if ckey not in channels:
                            channels[ckey] = writer.register_channel(*ckey, metadata=dict(channel.metadata))
                        writer.add_message(channels[ckey], message.log_time, message.data, message.publish_time)
            writer.finish()
        tmp.replace(target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target
