"""Compliant-motion mechanics: control and friction cones, contact response, sticking and sliding.

The one source of truth for the planner, the verifier and the simulator. Model (LMT):
commanded direction u, nature picks the actual direction v anywhere in the control cone
K = [u - theta, u + theta] and may change it at any moment; Coulomb friction with cone
half-angle alpha = atan(mu); generalized damper with B = identity, so the velocity is the
applied unit force plus the reaction of the contact.

All angles are radians. Directions are CCW from +x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .world import Edge, Vertex, World

#: Angular tolerance (radians) for deciding boundary cases of cone tests.
ANGLE_TOLERANCE = 1e-9

BREAK = "break"
STICK = "stick"
SLIDE_FORWARD = "slide+"  # along +tangent
SLIDE_BACKWARD = "slide-"  # along -tangent


def wrap_angle(a: float) -> float:
    """Angle folded into (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def angular_distance(a: float, b: float) -> float:
    """Unsigned smallest angle between two directions, in [0, pi]."""
    return abs(wrap_angle(a - b))


def unit(angle: float) -> tuple[float, float]:
    return (math.cos(angle), math.sin(angle))


@dataclass(frozen=True)
class Arc:
    """A closed arc of directions: centre +- half_width (half_width >= pi means all directions)."""

    center: float
    half_width: float

    def contains(self, angle: float, tol: float = ANGLE_TOLERANCE) -> bool:
        return self.half_width >= math.pi or angular_distance(angle, self.center) <= self.half_width + tol

    def meets(self, other: Arc, tol: float = ANGLE_TOLERANCE) -> bool:
        if self.half_width + other.half_width >= math.pi:
            return True
        return angular_distance(self.center, other.center) <= self.half_width + other.half_width + tol

    @property
    def lo(self) -> float:
        return self.center - self.half_width

    @property
    def hi(self) -> float:
        return self.center + self.half_width


def control_cone(u: float, theta: float) -> Arc:
    """K: the directions nature may choose under command u."""
    return Arc(u, theta)


def reaction_cone(edge: Edge, alpha: float) -> Arc:
    """Directions of the reaction forces an edge can supply: the friction cone about its normal."""
    return Arc(edge.normal_angle, alpha)


def corner_reaction_cone(e1: Edge, e2: Edge, alpha: float) -> Arc:
    """At a concave corner both edges push: the convex hull of the two friction cones.

    The normals of a concave corner differ by less than pi, so the hull is the arc spanning
    the short way between them, widened by alpha on both sides.
    """
    a1, a2 = e1.normal_angle, e2.normal_angle
    d = wrap_angle(a2 - a1)
    return Arc(a1 + d / 2.0, abs(d) / 2.0 + alpha)


def contact_mode(v_angle: float, edge: Edge, alpha: float) -> str:
    """What a single actual direction v does on an edge: break contact, stick, or slide."""
    v = unit(v_angle)
    vn = v[0] * edge.normal[0] + v[1] * edge.normal[1]
    vt = v[0] * edge.tangent[0] + v[1] * edge.tangent[1]
    if vn > ANGLE_TOLERANCE:
        return BREAK
    if vn >= -ANGLE_TOLERANCE:  # parallel to the edge: slides with v
        return SLIDE_FORWARD if vt > 0 else SLIDE_BACKWARD
    if angular_distance(v_angle + math.pi, edge.normal_angle) <= alpha + ANGLE_TOLERANCE:
        return STICK
    return SLIDE_FORWARD if vt > 0 else SLIDE_BACKWARD


def sliding_velocity(v_angle: float, edge: Edge, alpha: float) -> tuple[float, float]:
    """Velocity on an edge under actual direction v (generalized damper, B = identity).

    Pushing in, the normal reaction cancels v.n and friction of magnitude mu |v.n| opposes the
    tangential motion, so the speed along the edge is |v.t| - mu |v.n| (zero when it sticks).
    Breaking contact returns v itself.
    """
    v = unit(v_angle)
    vn = v[0] * edge.normal[0] + v[1] * edge.normal[1]
    vt = v[0] * edge.tangent[0] + v[1] * edge.tangent[1]
    if vn > ANGLE_TOLERANCE:
        return v
    mu = math.tan(alpha)
    speed = abs(vt) - mu * max(-vn, 0.0)
    if speed <= 0.0:
        return (0.0, 0.0)
    s = speed if vt > 0 else -speed
    return (s * edge.tangent[0], s * edge.tangent[1])


def relative_angle(u: float, edge: Edge) -> float:
    """Signed angle from the inward push direction -n to u, positive toward +tangent."""
    return wrap_angle(u - (edge.normal_angle + math.pi))


def can_stick_on_edge(edge: Edge, u: float, theta: float, alpha: float) -> bool:
    """Sticking possible on the edge iff -K meets the friction cone: angle(u, -n) <= theta + alpha."""
    return abs(relative_angle(u, edge)) <= theta + alpha + ANGLE_TOLERANCE


def can_break_contact(edge: Edge, u: float, theta: float) -> bool:
    """Some v in K leaves the edge (v.n > 0)."""
    return abs(relative_angle(u, edge)) + theta > math.pi / 2 + ANGLE_TOLERANCE


def guaranteed_slide_direction(edge: Edge, u: float, theta: float, alpha: float) -> int:
    """+1 / -1 if every v in K keeps contact, stays outside the friction cone and slides
    toward +tangent / -tangent; 0 otherwise.

    With beta the angle from -n to v (positive toward +t), that is alpha < beta <= pi/2 for
    all v in K (beta = pi/2 is motion parallel to the edge, which keeps sliding).
    """
    beta = relative_angle(u, edge)
    lo, hi = beta - theta, beta + theta
    if lo > alpha + ANGLE_TOLERANCE and hi <= math.pi / 2 + ANGLE_TOLERANCE:
        return 1
    if -hi > alpha + ANGLE_TOLERANCE and -lo <= math.pi / 2 + ANGLE_TOLERANCE:
        return -1
    return 0


def possible_slide_directions(edge: Edge, u: float, theta: float, alpha: float) -> set[int]:
    """Tangential directions (+1, -1) in which some v in K can make the robot slide."""
    beta = relative_angle(u, edge)
    lo, hi = beta - theta, beta + theta
    out: set[int] = set()
    # Sliding toward +t needs some beta' in (alpha, pi/2] inside [lo, hi]; toward -t in [-pi/2, -alpha).
    if hi > alpha + ANGLE_TOLERANCE and lo <= math.pi / 2 + ANGLE_TOLERANCE:
        out.add(1)
    if lo < -alpha - ANGLE_TOLERANCE and hi >= -math.pi / 2 - ANGLE_TOLERANCE:
        out.add(-1)
    return out


def pushes_into(edge: Edge, u: float, theta: float) -> bool:
    """Every v in K pushes into the edge (v.n < 0), so contact, once made, is kept."""
    return abs(relative_angle(u, edge)) + theta < math.pi / 2 - ANGLE_TOLERANCE


def can_stick_at_vertex(world: World, vertex: Vertex, u: float, theta: float, alpha: float) -> bool:
    """Sticking at a boundary vertex.

    Convex obstacle vertex (or flat): possible iff possible on either incident edge.
    Concave corner of free space: the reaction set is the convex hull of the two friction
    cones, and sticking is possible iff -K meets that hull (not the two edges separately:
    with alpha = 0 a corner holds the robot although neither edge can).
    """
    e_in, e_out = world.edges[vertex.incoming], world.edges[vertex.outgoing]
    if vertex.kind == "concave":
        hull = corner_reaction_cone(e_in, e_out, alpha)
        return hull.meets(Arc(u + math.pi, theta))
    return can_stick_on_edge(e_in, u, theta, alpha) or can_stick_on_edge(e_out, u, theta, alpha)


def sticking_edges(world: World, u: float) -> list[Edge]:
    """Edges of the free-space boundary on which the robot can stick under command u."""
    alpha, theta = world.friction_angle, world.control_error
    return [e for e in world.edges if can_stick_on_edge(e, u, theta, alpha)]


def sticking_vertices(world: World, u: float) -> list[Vertex]:
    alpha, theta = world.friction_angle, world.control_error
    return [v for v in world.vertices if can_stick_at_vertex(world, v, u, theta, alpha)]
