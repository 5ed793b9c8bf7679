"""Generated assemblies (chains and rows of rectangles) for tests and benchmarks."""

from __future__ import annotations

from .model import PUSHER, Assembly, Contact, Part, Pusher


def block_row(n: int, *, mu: float = 0.5, width: float = 400.0, height: float = 100.0,
              mass: float = 1.0, mu_support: float = 0.3, gravity: float = 9810.0,
              wall: bool = True) -> Assembly:
    """``n`` rectangles side by side on a flat fence (y = 0), each touching its neighbours
    along a common vertical edge (two point contacts each, Section III). With ``wall`` the
    pusher is L-shaped and also touches the first block's left edge."""
    parts = [Part(f"b{i}", [[i * width, 0], [(i + 1) * width, 0], [(i + 1) * width, height],
                            [i * width, height]], mass=mass, mu_support=mu_support)
             for i in range(n)]
    L = n * width
    if wall:
        pusher = Pusher([[-50, -50], [L + 50, -50], [L + 50, 0], [0, 0], [0, height],
                         [-50, height]])
    else:
        pusher = Pusher([[-50, -50], [L + 50, -50], [L + 50, 0], [-50, 0]])
    contacts = []
    for i in range(n):
        x0, x1 = i * width, (i + 1) * width
        contacts += [Contact(i, PUSHER, [x0, 0], [0, 1], mu),
                     Contact(i, PUSHER, [x1, 0], [0, 1], mu)]
        if i + 1 < n:
            contacts += [Contact(i, i + 1, [x1, 0], [-1, 0], mu),
                         Contact(i, i + 1, [x1, height], [-1, 0], mu)]
    if wall:
        contacts += [Contact(0, PUSHER, [0, 0], [1, 0], mu),
                     Contact(0, PUSHER, [0, height], [1, 0], mu)]
    return Assembly(parts, pusher, contacts, gravity)


def block_stack(n: int, *, mu: float = 0.5, width: float = 400.0, height: float = 100.0,
                mass: float = 1.0, mu_support: float = 0.3, gravity: float = 9810.0) -> Assembly:
    """A chain: ``n`` rectangles stacked in +y on a flat fence with a side wall at x = 0;
    only the first touches the fence; each touches the next along a common edge, and all
    touch the wall."""
    parts = [Part(f"s{i}", [[0, i * height], [width, i * height], [width, (i + 1) * height],
                            [0, (i + 1) * height]], mass=mass, mu_support=mu_support)
             for i in range(n)]
    H = n * height
    pusher = Pusher([[-50, -50], [width + 50, -50], [width + 50, 0], [0, 0], [0, H],
                     [-50, H]])
    contacts = [Contact(0, PUSHER, [0, 0], [0, 1], mu), Contact(0, PUSHER, [width, 0], [0, 1], mu)]
    for i in range(n):
        y0, y1 = i * height, (i + 1) * height
        contacts += [Contact(i, PUSHER, [0, y0], [1, 0], mu),
                     Contact(i, PUSHER, [0, y1], [1, 0], mu)]
        if i + 1 < n:
            contacts += [Contact(i + 1, i, [0, y1], [0, 1], mu),
                         Contact(i + 1, i, [width, y1], [0, 1], mu)]
    return Assembly(parts, pusher, contacts, gravity)
