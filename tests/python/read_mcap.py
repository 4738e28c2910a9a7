"""Read a lida MCAP recording back with the independent Python `mcap` reader.

usage: read_mcap.py FILE [--truncated]

Validates every chunk's CRC, decodes every JSON message as JSON (the Foxglove channels are
protobuf with protobuf schemas: check_foxglove.py decodes those), checks the schema encoding and
the metadata, and prints {"counts": {topic: n}, "metadata": {...}, "schemas": [...],
"channels": {topic: {"schema": name, "schema_data": text}}, "sha256": {topic: digest},
"log_times": {topic: [log time ns, ...] in sequence order}} as JSON.
With --truncated (a recorder killed before finishing), reads the file as a stream and counts
the messages of the chunks that were completely written.
"""

import hashlib
import json
import sys

from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Chunk, Message, Schema


def read_finished(path):
    counts, schemas, metadata, digests, channels, times = {}, set(), {}, {}, {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding == "protobuf":
                assert schema.encoding == "protobuf", schema.encoding
            else:
                assert schema.encoding == "jsonschema", schema.encoding
                assert isinstance(json.loads(schema.data), dict)
                assert channel.message_encoding == "json"
                body = json.loads(message.data)
                assert isinstance(body, dict), channel.topic
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            times.setdefault(channel.topic, []).append((message.sequence, message.log_time))
            digests.setdefault(channel.topic, hashlib.sha256()).update(message.data)
            schemas.add(schema.name)
            channels.setdefault(
                channel.topic,
                {"schema": schema.name, "schema_data": schema.data.decode("utf-8", "replace")},
            )
        for record in reader.iter_metadata():
            metadata[record.name] = record.metadata
    return {
        "counts": counts,
        "schemas": sorted(schemas),
        "metadata": metadata,
        "channels": channels,
        "sha256": {t: d.hexdigest() for t, d in digests.items()},
        "log_times": {t: [time for _, time in sorted(ts)] for t, ts in times.items()},
    }


def read_truncated(path):
    counts = {}
    channels = {}
    with open(path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, emit_chunks=False, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Channel):
                    channels[record.id] = (record.topic, record.message_encoding)
                elif isinstance(record, Message):
                    topic, encoding = channels[record.channel_id]
                    if encoding == "json":
                        json.loads(record.data)
                    counts[topic] = counts.get(topic, 0) + 1
        except Exception as e:  # noqa: BLE001 - the unfinished tail
            return {"counts": counts, "tail_error": type(e).__name__}
    return {"counts": counts, "tail_error": None}


if __name__ == "__main__":
    path = sys.argv[1]
    result = read_truncated(path) if "--truncated" in sys.argv else read_finished(path)
    print(json.dumps(result))
