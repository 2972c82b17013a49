"""Exact forward projections FP(S, u) and their stick sets.

The arrangement engine of strong backprojections (`arrangement.py`) in forward mode: rays
along +(u +- theta) from every free-space vertex and every vertex of the start set, reflected
forward where they land on an edge. The reachable set is uniform on the cells, so it is the closure of the start cells in
the cell motion graph. `sticking` is the part of it where the robot may end up stuck: reached
wall pieces on edges where sticking is possible, and reached sticking vertices (corners).
"""

from __future__ import annotations

from dataclasses import dataclass

import shapely
from shapely.geometry import GeometryCollection, MultiPoint
from shapely.geometry.base import BaseGeometry

from mplan.runtime.world import World

from .arrangement import build_arrangement
from .geometry import EMPTY, assemble

__all__ = ["ForwardProjection", "forward_projection", "stick_set"]


@dataclass(frozen=True)
class ForwardProjection:
    """`reachable`: every point some trajectory under u from the start set passes through
    (the start set included); `region`/`boundary`/`points` its 2-D, wall-segment and vertex
    parts; `sticking`: reached points where the robot may stop (segments and corner points)."""

    reachable: BaseGeometry
    region: BaseGeometry
    boundary: BaseGeometry
    points: BaseGeometry
    sticking: BaseGeometry
    direction_rad: float
    info: dict


def forward_projection(world: World, start: BaseGeometry, u: float) -> ForwardProjection:
    arr = build_arrangement(world, u, mode="forward", start=start)
    reached = arr.forward_closure(arr.start)
    reached[-1] = False
    region, boundary, points = assemble(*arr.geometry_of(reached))
    parts = [x for x in (region, boundary, points, start) if x is not None and not x.is_empty]
    reachable = shapely.union_all(parts) if parts else EMPTY
    _, slines, spts = arr.geometry_of(reached & arr.stick)
    stick_lines = shapely.simplify(shapely.line_merge(shapely.union_all(slines)), 0.0) \
        if slines else EMPTY
    spts = [p for p in spts if stick_lines.is_empty or stick_lines.distance(p) > world.tolerance]
    sparts = [x for x in (stick_lines, MultiPoint(spts) if spts else EMPTY) if not x.is_empty]
    if not sparts:
        sticking = EMPTY
    elif len(sparts) == 1:
        sticking = sparts[0]
    else:
        sticking = GeometryCollection(sparts)
    return ForwardProjection(reachable, region, boundary, points, sticking, u,
                             {**arr.info, "cells": arr.n_cells, "reached": int(reached.sum())})


def stick_set(world: World, start: BaseGeometry, u: float) -> BaseGeometry:
    """Every point where the robot may end up stuck under u from the start set."""
    return forward_projection(world, start, u).sticking
