from collections import deque

import pytest

from planshape.envs import load_map


def _bfs_steps(next_cell, flag_of_cell, start, goal, n_flags, all_flags):
    """Shortest number of steps from start to goal over (cell, flagmask), using the env's arrays."""
    bits = [0 if f < 0 else 1 << int(f) for f in flag_of_cell]
    nxt = [list(map(int, row)) for row in next_cell]
    full = (1 << n_flags) - 1
    s = (start, bits[start])
    dist = {s: 0}
    queue = deque([s])
    while queue:
        cell, mask = queue.popleft()
        if cell == goal:
            if not all_flags or mask == full:
                return dist[(cell, mask)]
            continue  # the episode ends at the goal
        for n in nxt[cell]:
            t = (n, mask | bits[n])
            if t not in dist:
                dist[t] = dist[(cell, mask)] + 1
                queue.append(t)
    return None


@pytest.fixture(scope="session")
def correct_map():
    return load_map("correct")


@pytest.fixture(scope="session")
def bfs_steps():
    return _bfs_steps
