"""The pose-state-observation agent explores the paper's 3x3 world of coloured rooms.

It starts in a corner knowing nothing, imagines a state for every room behind a door it sees, and moves
where it expects to learn most. We print its path, the step at which it had seen every room and the step at
which its map held every true transition (the paper's "structure learned"), beside the oracle: the fewest
moves that visit every room from that corner.
Run: python examples/explore_grid.py
"""

from aifgraph.envs import ACTION_NAMES, RoomsEnv, colour_name, format_layout, named_world, oracle
from aifgraph.experiments.episode import run_episode
from aifgraph.models.navigation import EXPLORER, NavigationAgent

world = named_world("grid_3x3")
start = (0, 0)
print("The world (one colour index per room):")
print(format_layout(world).rstrip())

agent = NavigationAgent(EXPLORER, seed=0)
trace = run_episode(RoomsEnv(world), agent, max_steps=100, start=start)

print("\nstep  room    colour     map states  action")
for t, (room, colour, size, action) in enumerate(zip(trace.poses, trace.colours, trace.map_size, trace.actions)):
    print(f"{t:>4}  {room!s:<7} {colour_name(colour):<10} {size:>10}  {ACTION_NAMES[action]}")

print(f"\nevery room visited at step {trace.steps_discovery}")
print(f"structure learned at step  {trace.steps_structure}")
print(f"oracle from {start}:        {oracle(world, start).value} moves")
print(f"states in the agent's map:  {agent.model.num_states} (rooms: {world.n_rooms})")
