"""Reads an MCAP recording with the `mcap` package (an independent reader)
and prints, as JSON: the message count per topic, each channel's schema name
and encodings, the metadata names, and the `/agents` message of one tick and
agent (argv[2], argv[3])."""

import json
import sys

from mcap.reader import make_reader


def main() -> None:
    path, tick, agent = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    counts: dict[str, int] = {}
    channels: dict[str, dict[str, str]] = {}
    sample = None
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            channels[channel.topic] = {
                "schema": schema.name if schema else "",
                "schema_encoding": schema.encoding if schema else "",
                "message_encoding": channel.message_encoding,
            }
            if channel.topic == "/agents" and sample is None:
                m = json.loads(message.data)
                if m["tick"] == tick and m["agent"] == agent:
                    sample = dict(m, log_time=message.log_time, publish_time=message.publish_time)
        metadata = [m.name for m in reader.iter_metadata()]
    json.dump({"counts": counts, "channels": channels, "metadata": metadata, "sample": sample}, sys.stdout)


if __name__ == "__main__":
    main()
