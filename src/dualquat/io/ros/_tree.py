"""The tf frame tree: one parent per child frame; the chain between two frames passes their common ancestor."""

from __future__ import annotations

from collections.abc import Iterable

from ...errors import DualQuatError

__all__ = ["Edge", "FrameTree", "Step"]

Edge = tuple[str, str]
#: One step of a chain: the edge ``(parent, child)`` and whether it is used as stored
#: (``T_parent_child``, going down the tree) or inverted (going up).
Step = tuple[Edge, bool]


def _names(frames: Iterable[str]) -> str:
    return ", ".join(sorted(frames)) or "none"


class FrameTree:
    """The frames and edges of a bag, arranged as tf arranges them.

    Parameters
    ----------
    edges : iterable of (parent, child)
        Every edge the bag holds (static and time-stamped alike).
    where : str
        How errors name the bag(s), e.g. ``"calib.bag"``.
    """

    def __init__(self, edges: Iterable[Edge], where: str) -> None:
        self.where = where
        self.edges: tuple[Edge, ...] = tuple(sorted(set(edges)))
        self.parents: dict[str, list[str]] = {}
        for parent, child in self.edges:
            self.parents.setdefault(child, []).append(parent)
        self.frames: tuple[str, ...] = tuple(sorted({f for e in self.edges for f in e}))

    def _error(self, problem: str) -> DualQuatError:
        return DualQuatError(f"{self.where}: {problem}")

    def check_frame(self, frame: str) -> None:
        """DualQuatError unless `frame` is in the bag (the message lists the frames it holds)."""
        if frame not in self.frames:
            raise self._error(f"frame {frame!r} is not in the bag; its frames are: {_names(self.frames)}")

    def ancestors(self, frame: str) -> list[str]:
        """`frame`, its parent, its parent's parent, ... up to its root."""
        chain = [frame]
        while (parents := self.parents.get(chain[-1])) is not None:
            if len(parents) > 1:
                raise self._error(f"frame {chain[-1]!r} has {len(parents)} parents ({_names(parents)}); tf allows one")
            if parents[0] in chain:
                raise self._error(
                    f"the frames form a loop: {' -> '.join([*chain[chain.index(parents[0]) :], parents[0]])}"
                )
            chain.append(parents[0])
        return chain

    def root(self, frame: str) -> str:
        """The root of the tree `frame` belongs to."""
        return self.ancestors(frame)[-1]

    def path(self, a: str, b: str) -> list[Step]:
        """The steps from frame `a` to frame `b`, in the order ``T_a_b`` multiplies them.

        Up from `a` to the first common ancestor (edges inverted), then down to `b`.

        Raises
        ------
        DualQuatError
            If a frame is not in the bag, or the two are not connected (the message names
            the roots of both trees and lists the frames of the bag).
        """
        self.check_frame(a)
        self.check_frame(b)
        up, down = self.ancestors(a), self.ancestors(b)
        common = next((f for f in up if f in set(down)), None)
        if common is None:
            raise self._error(
                f"frames {a!r} and {b!r} are not connected: {a!r} is in the tree of {up[-1]!r}, "
                f"{b!r} in that of {down[-1]!r}; the bag's frames are: {_names(self.frames)}"
            )
        steps: list[Step] = [((up[i + 1], up[i]), False) for i in range(up.index(common))]
        steps += [((down[i + 1], down[i]), True) for i in reversed(range(down.index(common)))]
        return steps

    def lines(self, label: dict[Edge, str] | None = None) -> list[str]:
        """The trees as indented lines, each child under its parent (with ``label[edge]`` after it)."""
        children: dict[str, list[str]] = {}
        for parent, child in self.edges:
            children.setdefault(parent, []).append(child)
        roots = [f for f in self.frames if f not in self.parents]
        out: list[str] = []

        def walk(frame: str, depth: int, seen: frozenset[str]) -> None:
            for child in children.get(frame, []):
                text = label.get((frame, child), "") if label else ""
                out.append(f"{'  ' * depth}{child}" + (f"  {text}" if text else ""))
                if child not in seen:
                    walk(child, depth + 1, seen | {child})

        for r in roots:
            out.append(r)
            walk(r, 1, frozenset({r}))
        placed = {line.split()[0] for line in out}
        loose = [f for f in self.frames if f not in placed]  # frames on a loop have no root
        if loose:
            out.append(f"(in a loop: {_names(loose)})")
        return out
