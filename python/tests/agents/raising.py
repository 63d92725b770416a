"""A Python agent whose own code raises at tick 300 (a test of the fault path)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))

from agent import SwapAgent  # noqa: E402  (the example agent, by path)

from safeswarm.agent import main  # noqa: E402

RAISE_AT = 300


class Raising(SwapAgent):
    def __call__(self, agent, tick):
        if tick.tick == RAISE_AT:
            raise RuntimeError(f"agent {agent.id}: a deliberate failure at tick {tick.tick}")
        return super().__call__(agent, tick)


if __name__ == "__main__":
    sys.exit(main(Raising()))
