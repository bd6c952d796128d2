"""Reads a cairn-view MCAP recording with the independent Python readers (`mcap`,
`mcap-protobuf-support`) and checks that every message decodes with the schema embedded in
the file: protobuf channels through the FileDescriptorSet in their schema record, liveliness
channels as JSON. Prints one JSON object: messages per schema, and the topics seen.

Exit status 0 only if the file has messages and every one decoded; 1 otherwise, with what
failed on stderr. Used by view/tests/mcap_python.rs (feature `mcap-python`).
"""

import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main(path: str) -> int:
    factory = DecoderFactory()
    decoders = {}
    counts = {}
    topics = set()
    failures = []
    subjects_ok = 0
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            topics.add(channel.topic)
            name = schema.name if schema else "(none)"
            try:
                if channel.message_encoding == "protobuf":
                    if schema is None or schema.encoding != "protobuf":
                        raise ValueError("a protobuf channel without a protobuf schema")
                    decoder = decoders.get(schema.id)
                    if decoder is None:
                        decoder = factory.decoder_for(channel.message_encoding, schema)
                        decoders[schema.id] = decoder
                    msg = decoder(message.data)
                    if msg.DESCRIPTOR.full_name != name:
                        raise ValueError(f"decoded as {msg.DESCRIPTOR.full_name}")
                    if msg.header.protocol_version != 1:
                        raise ValueError(f"protocol version {msg.header.protocol_version}")
                    # A robot's message is about the robot its key names.
                    parts = channel.topic.split("/")
                    if len(parts) > 3 and parts[2] == "robot":
                        subject = next(
                            getattr(msg, field)
                            for field in ("robot", "layer", "holder")
                            if hasattr(msg, field)
                        )
                        if str(subject) != parts[3]:
                            raise ValueError(f"subject {subject} on {channel.topic}")
                        subjects_ok += 1
                elif channel.message_encoding == "json":
                    if schema is None or schema.encoding != "jsonschema":
                        raise ValueError("a json channel without a JSON schema")
                    value = json.loads(message.data)
                    if not isinstance(value.get("alive"), bool):
                        raise ValueError(f"liveliness message {value!r}")
                else:
                    raise ValueError(f"message encoding {channel.message_encoding!r}")
            except Exception as e:  # every failure is reported, none stops the count
                failures.append(f"{channel.topic} ({name}): {e}")
                continue
            counts[name] = counts.get(name, 0) + 1
    print(json.dumps({"counts": counts, "topics": sorted(topics), "subjects_checked": subjects_ok}))
    for f in failures[:20]:
        print(f"failed: {f}", file=sys.stderr)
    if failures:
        print(f"{len(failures)} messages did not decode", file=sys.stderr)
        return 1
    if not counts:
        print("the recording holds no messages", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
