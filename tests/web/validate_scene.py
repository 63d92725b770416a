"""Validates every `/scene` (foxglove.SceneUpdate), `/tf`
(foxglove.FrameTransforms) and `/log` (foxglove.Log) message of an MCAP
recording (argv[1]) against Foxglove's own JSON schemas (argv[2]: a folder
with SceneUpdate.json, FrameTransforms.json and Log.json, taken from the npm
package `@foxglove/schemas`) with the `jsonschema` package, and prints, as
JSON, the count validated per topic, each topic's schema name, the first
errors, and what the scenes draw: the arrows in all, the most points of a
`links` line list, the child frames of the first `/tf` and the frame ids
the scenes use. Each arrow is also checked against `/agents` of its tick:
its tail at an agent's p, its rotation taking +x onto that agent's u or û,
its shaft ARROW_SCALE_S · ‖u‖ long (`arrow_mismatches` lists the first that
are not)."""

import json
import sys

import jsonschema
from mcap.reader import make_reader

# verify/src/record_scene_arrow.rs: ARROW_SCALE_S [s].
ARROW_SCALE_S = 0.05
# Tolerance on a position [m] and on a control [m/s², relative above 1].
EPS = 1e-9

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


def drawn_vector(a):
    """The vector an arrow draws: R(q) x̂ times its shaft over ARROW_SCALE_S."""
    q, n = a["pose"]["orientation"], a["shaft_length"] / ARROW_SCALE_S
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    return [n * (1 - 2 * (y * y + z * z)), n * 2 * (x * y + w * z), n * 2 * (x * z - w * y)]


def pad(xs):
    """A planar vector [x, y] as [x, y, 0]."""
    return list(xs) + [0.0] * (3 - len(xs))


def close(a, b, tol):
    return all(abs(u - v) <= tol * max(1.0, abs(v)) for u, v in zip(a, b))


def check_arrows(scenes, agents):
    """Every arrow of a scene is the u or û of an agent at that tick."""
    bad = []
    for time, scene in scenes:
        rows = agents.get(time, [])
        for e in scene["entities"]:
            for a in e["arrows"]:
                p = a["pose"]["position"]
                at, v = [p["x"], p["y"], p["z"]], drawn_vector(a)
                if not any(
                    close(at, pad(r["p"]), EPS) and (close(v, pad(r["u"]), 1e-6) or close(v, pad(r["u_nominal"]), 1e-6))
                    for r in rows
                ):
                    if len(bad) < 5:
                        bad.append(f"t = {time} ns: arrow at {at} drawing {v} is no agent's u or û")
    return bad


def main() -> None:
    path, folder = sys.argv[1], sys.argv[2]
    validators = load(folder)
    counts = {topic: 0 for topic, _ in TOPICS}
    schemas = {}
    errors = []
    stats = {"arrows": 0, "link_points": 0, "frame_ids": set(), "tf_children": None}
    scenes, agents = [], {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.topic == "/agents":
                agents.setdefault(message.log_time, []).append(json.loads(message.data))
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
                scenes.append((message.log_time, data))
            elif channel.topic == "/tf" and stats["tf_children"] is None:
                stats["tf_children"] = [(t["parent_frame_id"], t["child_frame_id"]) for t in data["transforms"]]
    stats["frame_ids"] = sorted(str(i) for i in stats["frame_ids"])
    stats["arrow_mismatches"] = check_arrows(scenes, agents)
    print(json.dumps({"counts": counts, "schemas": schemas, "errors": errors, **stats}))


if __name__ == "__main__":
    main()
