"""Validates every `/scene` (foxglove.SceneUpdate), `/tf`
(foxglove.FrameTransforms) and `/log` (foxglove.Log) message of an MCAP
recording (argv[1]) against Foxglove's own JSON schemas (argv[2]: a folder
with SceneUpdate.json, FrameTransforms.json and Log.json, taken from the npm
package `@foxglove/schemas`) with the `jsonschema` package, and prints, as
JSON, the count validated per topic, each topic's schema name, the first
errors, and what the scenes draw: the arrows in all, the most points of a
`links` line list, the child frames of the first `/tf` and the frame ids
the scenes use."""

import json
import sys

import jsonschema
from mcap.reader import make_reader

TOPICS = (("/scene", "SceneUpdate"), ("/tf", "FrameTransforms"), ("/log", "Log"))


def load(folder):
    validators = {}
    for topic, name in TOPICS:
        with open(f"{folder}/{name}.json", encoding="utf-8") as f:
            schema = json.load(f)
        cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft7Validator)
        cls.check_schema(schema)
        validators[topic] = cls(schema)
    return validators


def drawn(scene, stats):
    for e in scene.get("entities", []):
        stats["arrows"] += len(e.get("arrows", []))
        stats["frame_ids"].add(e.get("frame_id"))
        if e.get("id") == "links":
            for line in e.get("lines", []):
                if line.get("type") == 2:
                    stats["link_points"] = max(stats["link_points"], len(line.get("points", [])))


def main() -> None:
    path, folder = sys.argv[1], sys.argv[2]
    validators = load(folder)
    counts = {topic: 0 for topic, _ in TOPICS}
    schemas = {}
    errors = []
    stats = {"arrows": 0, "link_points": 0, "frame_ids": set(), "tf_children": None}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.topic not in validators:
                continue
            counts[channel.topic] += 1
            schemas[channel.topic] = schema.name if schema else ""
            data = json.loads(message.data)
            for e in validators[channel.topic].iter_errors(data):
                if len(errors) < 5:
                    errors.append(f"{channel.topic} message {message.sequence}: {list(e.path)}: {e.message}")
            if channel.topic == "/scene":
                drawn(data, stats)
            elif channel.topic == "/tf" and stats["tf_children"] is None:
                stats["tf_children"] = [(t["parent_frame_id"], t["child_frame_id"]) for t in data["transforms"]]
    stats["frame_ids"] = sorted(str(i) for i in stats["frame_ids"])
    print(json.dumps({"counts": counts, "schemas": schemas, "errors": errors, **stats}))


if __name__ == "__main__":
    main()
