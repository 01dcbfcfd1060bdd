"""Magnet operations the stochastic strategy and the faults need.

The physics ``World`` offers arming and releasing magnets; the stochastic
strategy and the faults also need to

- snap two assemblies together by a plan bond at once (the stochastic
  strategy's collision bonding): :func:`snap_side`;
- release one side link only (a detachment or a magnet failure reverses one
  plan bond; releasing every link of a middle piece would leave assemblies
  that are no plan species): :func:`unlink_side`;
- release a robot's bar magnet outside its controller (a magnet failure,
  the releasing robot of a stochastic bond) with the body interface's
  command cache kept in step: :func:`release_bar`;
- split an assembly by the reverse of the bond that made it, and tell the
  controllers where the parts went: :func:`split_assembly`.

The two world-level operations are the physics' ``World.snap_side`` and
``World.unlock_link``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass


@dataclass(frozen=True)
class Split:
    """An assembly split by reversing a plan bond.

    Attributes:
        species: The species of the assembly that split.
        parts: The two parts' species, in the bond's reactant order.
        groups: The two parts' pieces (same order).
        link: ``(piece, face, other piece, other face)`` of the released link.
    """

    species: str
    parts: tuple[str, str]
    groups: tuple[frozenset[int], frozenset[int]]
    link: tuple[int, str, int, str]

    @property
    def product_label(self) -> str:
        """``"5+6"``: the parts, as ``events.csv`` writes an unbond's reactants."""
        return "+".join(self.parts)


def release_bar(sim, r: int) -> None:
    """Release (and disarm) robot ``r``'s bar magnet now; keeps the command cache in step.

    The unlock is reported by the world's next step, like a commanded release.
    """
    sim.body.release_bar(r)


def snap_side(world, a: int, fa: str, b: int, fb: str) -> None:
    """Lock face ``fb`` of piece ``b`` to face ``fa`` of piece ``a`` now.

    The group of ``b`` (with the robots that hold it, none for the stochastic
    strategy's releasing side) is moved rigidly so the faces coincide with
    opposed axes, as a magnet lock does (``docs/physics.md``). No lock event
    is produced: the caller reports it.
    """
    world.snap_side(a, fa, b, fb)


def unlink_side(world, a: int, fa: str) -> None:
    """Release the one side link at face ``fa`` of piece ``a`` (safe twice).

    ``World.unlock_side`` would release every link of a piece; only this one
    goes (constraint removed, released pair refractory, unlock reported by
    the next step).
    """
    world.unlock_link(a, fa)


def _links(world, group: Iterable[int]) -> list[tuple[int, str, int, str]]:
    out = []
    for p in sorted(group):
        for f, (q, fq) in sorted(world.side_links(p).items()):
            if p < q:
                out.append((p, f, q, fq))
    return out


def _component(start: int, links: list[tuple[int, str, int, str]]) -> frozenset[int]:
    adj: dict[int, set[int]] = {}
    for p, _f, q, _fq in links:
        adj.setdefault(p, set()).add(q)
        adj.setdefault(q, set()).add(p)
    seen, todo = {start}, [start]
    while todo:
        for o in adj.get(todo.pop(), ()):
            if o not in seen:
                seen.add(o)
                todo.append(o)
    return frozenset(seen)


def reverse_link(world, book, plan, group: frozenset[int]) -> Split | None:
    """The link whose release reverses the plan bond that made ``group``'s species.

    Returns:
        The split it would make, or None (a base piece, or no such link).
    """
    species = book.species_of[min(group)]
    bond = plan.bond_producing(species)
    if bond is None or len(group) < 2:
        return None
    links = _links(world, group)
    faces = world.puzzle.bond_geometry(bond).faces()
    types = book.piece_types
    for link in links:
        p, f, q, fq = link
        if faces is not None and {(types[p], f), (types[q], fq)} != set(faces):
            continue
        rest = [ln for ln in links if ln != link]
        gp = _component(p, rest)
        gq = frozenset(group) - gp
        sp, sq = book.species_for(gp), book.species_for(gq)
        if sorted((sp, sq)) != sorted(bond.reactants):
            continue
        if sp != bond.reactants[0]:
            gp, gq, sp, sq = gq, gp, sq, sp
        return Split(species, (sp, sq), (gp, gq), link)
    return None


def handle_piece(book, part: Iterable[int], species: str, puzzle) -> int:
    """The piece whose top magnet a robot holds for a part of ``species`` (``Puzzle.held``)."""
    members = sorted(part)
    held = puzzle.held.get(species)
    want = puzzle.cells[species][held].type if held is not None else None
    for p in members:
        if book.piece_types[p] == want:
            return p
    return members[0]


def rouse(sim, pieces: Iterable[int]) -> None:
    """Step these pieces this step (their controllers changed state from outside).

    A piece asleep for good (NULL_STATE) is woken too: its new state is
    logged by the step, and a FREE handle becomes a beacon again.
    """
    agents = sim.pieces
    for p in pieces:
        agents.forever[p] = False
        agents.touch(p)


def split_assembly(sim, k: int, split: Split, *, tell_controllers: bool) -> None:
    """Release ``split``'s link and, if asked, tell robots and pieces where the parts went.

    The part whose piece a robot's bar holds stays on that robot
    (``StochasticRobotController.broke``); a part on the floor offers its
    handle piece as FREE (``StochasticPieceController.split``).
    """
    p, f, _q, _fq = split.link
    unlink_side(sim.world, p, f)
    if not tell_controllers:
        return
    book = sim.book
    broken = sim.broken_robots
    for part, species in zip(split.groups, split.parts, strict=True):
        held = [q for q in sorted(part) if q in book.holder]
        if held:
            handle = held[0]
            r = book.holder[handle]
            if r not in broken:
                sim.robots[r].broke(k, species)
        else:
            handle = handle_piece(book, part, species, sim.puzzle)
        for q in sorted(part):
            sim.pieces.ctrls[q].split(k, species, held=bool(held), handle=q == handle)
        rouse(sim, part)
