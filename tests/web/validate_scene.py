"""Validates every `/scene` (foxglove.SceneUpdate) and `/log` (foxglove.Log)
message of an MCAP recording (argv[1]) against Foxglove's own JSON schemas
(argv[2]: a folder with SceneUpdate.json and Log.json, taken from the npm
package `@foxglove/schemas`) with the `jsonschema` package, and prints, as
JSON, the count validated per topic and the first errors."""

import json
import sys

import jsonschema
from mcap.reader import make_reader


def main() -> None:
    path, folder = sys.argv[1], sys.argv[2]
    validators = {}
    for topic, name in (("/scene", "SceneUpdate"), ("/log", "Log")):
        with open(f"{folder}/{name}.json", encoding="utf-8") as f:
            schema = json.load(f)
        cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft7Validator)
        cls.check_schema(schema)
        validators[topic] = cls(schema)
    counts = {"/scene": 0, "/log": 0}
    schemas = {}
    errors = []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.topic not in validators:
                continue
            counts[channel.topic] += 1
            schemas[channel.topic] = schema.name if schema else ""
            for e in validators[channel.topic].iter_errors(json.loads(message.data)):
                if len(errors) < 5:
                    errors.append(f"{channel.topic} message {message.sequence}: {list(e.path)}: {e.message}")
    print(json.dumps({"counts": counts, "schemas": schemas, "errors": errors}))


if __name__ == "__main__":
    main()
