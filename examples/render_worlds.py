"""Render every named world through MiniGrid to a PNG, and print its rooms, colours and oracle from every start.

Usage: python examples/render_worlds.py [OUT_DIR] [--room-size N] [--tile-size PX]
(default OUT_DIR: ./world_renders). The MiniGrid agent is drawn in the first room (row-major).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the non-interactive backend)

from aifgraph.envs import WORLD_NAMES, MiniGridRooms, colour_name, named_world, oracle  # noqa: E402
from aifgraph.envs.layout import format_layout  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", nargs="?", default="world_renders", type=Path, help="folder for the PNGs")
    parser.add_argument("--room-size", type=int, default=3, help="floor tiles per room side (odd, >= 3)")
    parser.add_argument("--tile-size", type=int, default=32, help="pixels per tile")
    args = parser.parse_args()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    for name in WORLD_NAMES:
        world = named_world(name)
        env = MiniGridRooms(world, room_size=args.room_size, tile_size=args.tile_size, render_mode="rgb_array")
        env.reset(seed=0, options={"start": world.rooms[0]})
        path = args.out_dir / f"{name}.png"
        plt.imsave(path, env.render())
        env.close()
        print(describe(name), f"picture: {path}", sep="\n", end="\n\n")


def describe(name: str) -> str:
    """Layout, colour names and the oracle (fewest moves to visit every room) from each start, as text."""
    world = named_world(name)
    rows, cols = world.shape
    used = sorted({world.colour(cell) for cell in world.rooms})
    lines = [
        f"{name}: {rows}x{cols} grid, {world.n_rooms} rooms, {len(used)} colours",
        format_layout(world).rstrip("\n"),
        "colours: " + ", ".join(f"{c}={colour_name(c)}" for c in used),
        "oracle from each start ('.' = void):",
    ]
    values = {cell: oracle(world, cell).value for cell in world.rooms}  # exact: named worlds have <= 24 rooms
    width = max(len(str(v)) for v in values.values())
    for row in range(rows):
        lines.append("  " + " ".join(str(values.get((row, col), ".")).rjust(width) for col in range(cols)))
    return "\n".join(lines)


if __name__ == "__main__":
    main()
