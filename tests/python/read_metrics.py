"""Print the `/lida/metrics` channel of a lida MCAP recording, read with the independent Python
`mcap` reader, as JSON: {"schema": name, "encoding": ..., "schema_encoding": ...,
"samples": [{...}, ...]} in log order, each sample with its "log_time".

usage: read_metrics.py FILE
"""

import json
import sys

from mcap.reader import make_reader


def main(path):
    out = {"samples": []}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for schema, channel, message in reader.iter_messages(topics=["/lida/metrics"]):
            out["schema"] = schema.name
            out["schema_encoding"] = schema.encoding
            out["encoding"] = channel.message_encoding
            assert isinstance(json.loads(schema.data), dict)
            sample = json.loads(message.data)
            sample["log_time"] = message.log_time
            out["samples"].append(sample)
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
