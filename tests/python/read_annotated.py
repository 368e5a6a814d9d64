"""Reads an annotated MCAP with the reference Python reader (mcap, pinned in requirements.txt)
and prints, as JSON: messages per topic, each topic's schema name and encodings, the metadata
record names, whether each added channel's messages are valid JSON in log-time order, and a
SHA-256 of every original (non-/mlcp_audit) message's topic, times and bytes in file order.

    python read_annotated.py FILE.mcap"""

import hashlib
import json
import sys

from mcap.reader import make_reader


def main(path):
    counts, kinds, ordered, last = {}, {}, {}, {}
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            kinds[channel.topic] = [schema.name if schema else "", schema.encoding if schema else "",
                                    channel.message_encoding]
        metadata = sorted(m.name for m in reader.iter_metadata())
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            if topic.startswith("/mlcp_audit/"):
                json.loads(message.data)
                ordered[topic] = ordered.get(topic, True) and message.log_time >= last.get(topic, 0)
                last[topic] = message.log_time
            else:
                digest.update(topic.encode())
                digest.update(message.sequence.to_bytes(4, "little"))
                digest.update(message.log_time.to_bytes(8, "little"))
                digest.update(message.publish_time.to_bytes(8, "little"))
                digest.update(message.data)
    print(json.dumps({"counts": counts, "kinds": kinds, "metadata": metadata,
                      "ordered": ordered, "original_sha256": digest.hexdigest()}))


if __name__ == "__main__":
    main(sys.argv[1])
