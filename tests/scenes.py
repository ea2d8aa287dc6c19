"""Hand-built scenes with known bridges, for the tests of bridge identification.

Every scene is made of unit-diameter mobile grains ("members") at chosen positions and fixed
grains placed exactly in contact below them along chosen contact normals. Each mobile grain
gets exactly three contacts, so its stabilising triplet is known by construction; `Scene.check`
verifies that no contact other than the intended ones exists.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

import bridges as br

HEIGHT = 2.0


def tilted(horizontal, tilt):
    """Unit normal with a horizontal direction (2,) and a tilt from the vertical (radians)."""
    horizontal = np.asarray(horizontal, dtype=float)
    horizontal = horizontal / np.linalg.norm(horizontal)
    return np.array([np.sin(tilt) * horizontal[0], np.sin(tilt) * horizontal[1], np.cos(tilt)])


@dataclass
class Scene:
    """Mobile grains, fixed supports, and the contacts they are meant to have."""

    mobile: list = field(default_factory=list)
    fixed: list = field(default_factory=list)
    intended: set = field(default_factory=set)

    def add_mobile(self, position) -> int:
        self.mobile.append(np.asarray(position, dtype=float))
        return len(self.mobile) - 1

    def touch(self, a: int, b: int):
        self.intended.add((min(a, b), max(a, b)))

    def support(self, member: int, normal) -> int:
        """A fixed grain under ``member`` along the contact normal (from it to the member)."""
        self.fixed.append(self.mobile[member] - np.asarray(normal, dtype=float))
        index = -len(self.fixed)  # resolved to a packing index by packing()
        self.intended.add((member, index))
        return index

    def index(self, i: int) -> int:
        return i if i >= 0 else len(self.mobile) + (-i - 1)

    def packing(self, box=None, shift=(0.0, 0.0, 0.0), rotation=0.0) -> br.Packing:
        centres = np.array(self.mobile + self.fixed)
        c, s = np.cos(rotation), np.sin(rotation)
        centres = centres @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + np.asarray(shift)
        fixed = np.r_[np.zeros(len(self.mobile), bool), np.ones(len(self.fixed), bool)]
        return br.Packing(centres, 0.5, box=box, fixed=fixed)

    def intended_pairs(self) -> set:
        return {tuple(sorted((self.index(a), self.index(b)))) for a, b in self.intended}

    def check(self, packing: br.Packing, tol: float = 1e-6):
        """Raise if the packing's mobile-grain contacts are not exactly the intended ones."""
        pairs = br.contacts(packing, tol=tol)
        n_mobile = len(self.mobile)
        found = {tuple(p) for p in pairs.tolist() if p[0] < n_mobile}
        if found != self.intended_pairs():
            raise AssertionError(f"scene contacts {sorted(found)} differ from the intended "
                                 f"{sorted(self.intended_pairs())}")


def zigzag_chain(scene: Scene, n: int, origin=(0.0, 0.0), heading=0.0, tilt=np.pi / 4,
                 width=0.5, end_spread=np.pi / 3):
    """A linear bridge of ``n`` members zig-zagging horizontally at height HEIGHT.

    Consecutive members touch; each interior member rests on one support on the outer side of
    its zig, each end member on two supports behind it. Returns the members in chain order and
    the base particles in chain order.
    """
    along = np.array([np.cos(heading), np.sin(heading)])
    across = np.array([-along[1], along[0]])
    step = np.sqrt(1.0 - width ** 2)
    members = []
    for k in range(n):
        side = 0.5 if k % 2 == 0 else -0.5
        xy = np.asarray(origin) + k * step * along + side * width * across
        members.append(scene.add_mobile([xy[0], xy[1], HEIGHT]))
    for a, b in pairwise(members):
        scene.touch(a, b)
    base = []
    for k, member in enumerate(members):
        if 0 < k < n - 1:
            outward = across if k % 2 == 0 else -across
            base.append(scene.support(member, tilted(-outward, tilt)))
            continue
        neighbour = members[1] if k == 0 else members[-2]
        # supports behind the end member: normals lean towards the neighbour
        toward = scene.mobile[neighbour][:2] - scene.mobile[member][:2]
        toward /= np.linalg.norm(toward)
        normals = []
        # unequal spreads: the two supports are at different distances from the neighbour
        for angle in (end_spread, -0.8 * end_spread):
            c, s = np.cos(angle), np.sin(angle)
            direction = np.array([c * toward[0] - s * toward[1], s * toward[0] + c * toward[1]])
            normals.append(tilted(direction, tilt))
        supports = [scene.support(member, nm) for nm in normals]
        # chain order: the support nearer the neighbouring member goes on its side
        distance = {i: np.linalg.norm(scene.fixed[-i - 1] - scene.mobile[neighbour])
                    for i in supports}
        supports.sort(key=distance.get, reverse=(k == 0))
        base.extend(supports)
    return members, base


def ring(scene: Scene, m: int, centre=(0.0, 0.0), tilt=np.pi / 4):
    """A loop of ``m`` >= 3 members on a regular polygon of unit side; one support each."""
    radius = 1.0 / (2.0 * np.sin(np.pi / m))
    members = []
    for k in range(m):
        angle = 2 * np.pi * k / m
        members.append(scene.add_mobile([centre[0] + radius * np.cos(angle),
                                         centre[1] + radius * np.sin(angle), HEIGHT]))
    for k in range(m):
        scene.touch(members[k], members[(k + 1) % m])
        angle = 2 * np.pi * k / m
        scene.support(members[k], tilted([-np.cos(angle), -np.sin(angle)], tilt))
    return members


def star(scene: Scene, centre=(0.0, 0.0), reach=0.7, tilt=np.pi / 4, spread=np.pi / 3):
    """A branch: one member on top of three, each of those on two supports."""
    drop = np.sqrt(1.0 - reach ** 2)
    top = scene.add_mobile([centre[0], centre[1], HEIGHT + drop])
    legs = []
    for k in range(3):
        angle = 2 * np.pi * k / 3
        outward = np.array([np.cos(angle), np.sin(angle)])
        leg = scene.add_mobile([centre[0] + reach * outward[0],
                                centre[1] + reach * outward[1], HEIGHT])
        scene.touch(top, leg)
        for sign in (1, -1):
            c, s = np.cos(spread), np.sin(sign * spread)
            inward = -np.array([c * outward[0] - s * outward[1], s * outward[0] + c * outward[1]])
            scene.support(leg, tilted(inward, tilt))
        legs.append(leg)
    return top, legs


def staircase(scene: Scene, steps: int, rng, tilt_range=(0.75, 0.95)):
    """Grains each resting on the previous one and two supports, all below it."""
    first = scene.add_mobile([0.0, 0.0, HEIGHT])
    azimuth = rng.uniform(0, 2 * np.pi)
    for _ in range(3):
        scene.support(first, tilted([np.cos(azimuth), np.sin(azimuth)],
                                    rng.uniform(*tilt_range)))
        azimuth += 2 * np.pi / 3 + rng.uniform(-0.2, 0.2)
    grains = [first]
    for _ in range(steps - 1):
        azimuth = rng.uniform(0, 2 * np.pi)
        normals = []
        for _ in range(3):
            normals.append(tilted([np.cos(azimuth), np.sin(azimuth)], rng.uniform(*tilt_range)))
            azimuth += 2 * np.pi / 3 + rng.uniform(-0.2, 0.2)
        grain = scene.add_mobile(scene.mobile[grains[-1]] + normals[0])
        scene.touch(grains[-1], grain)
        for normal in normals[1:]:
            scene.support(grain, normal)
        grains.append(grain)
    return grains
