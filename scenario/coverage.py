"""Row coverage of a field (shapely 2): rows clipped by the field minus its holes, one route.

The worked area is the field minus its holes, shrunk by the headland width. Rows `working_width`
apart run along the row angle across it; a hole or a concave edge splits a row into pieces.
Pieces are grouped into blocks (a piece continues the block of the one piece it overlaps in
the row below; a split starts new blocks), as in a boustrophedon cell decomposition. The route
starts at the lowest row, finishes a block before it leaves it, and always takes the cheapest
next piece that a feasible, clear turn reaches: a U-turn (semicircle, or quarter-straight-quarter) between parallel rows far
enough apart, otherwise the shortest curvature-bounded (Dubins) path — the bulb (Omega) turn
between narrow rows, or the join around a hole. Turns never cross a hole and, with a headland,
stay inside the field boundary.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon

from controller.approach import dubins
from controller.reference import STRAIGHT, TURN, Line, Segment
from scenario.errors import ScenarioError
from scenario.turns import u_turn

TURN_PATTERNS = ("auto", "semicircle", "bulb", "skip")
MIN_PIECE_M = 1.0  # shorter row pieces (slivers at corners) are not worth a turn
MAX_ROWS = 2000  # a field needing more rows than this is almost surely a unit mistake
MIN_LINE_M = 1e-3  # row ends closer than this along the row count as lined up


@dataclass(frozen=True)
class CoverageSpec:
    working_width: float
    row_angle_deg: float | None  # None: auto (fewest row pieces, then longest rows)
    headland_width: float
    turn: str
    turn_radius: float | None  # None: semicircles of half the row spacing, bulbs of min_radius
    min_radius: float  # the vehicle's feasible minimum
    v_straight: float
    v_turn: float

    @property
    def radius(self) -> float:
        """The smallest radius any turn of the route uses."""
        return self.turn_radius if self.turn_radius is not None else self.min_radius


@dataclass(frozen=True)
class Piece:
    row: int
    offset: float  # across-row coordinate c
    a0: float  # along-row extent
    a1: float


@dataclass(frozen=True)
class Coverage:
    area: Polygon | MultiPolygon  # the worked area (field - holes - headland)
    pieces: tuple[Piece, ...]
    segments: tuple[Segment, ...]
    row_angle: float  # rad


def worked_area(field: Polygon, headland_width: float) -> Polygon | MultiPolygon:
    area = field.buffer(-headland_width, join_style="mitre") if headland_width > 0 else field
    if area.is_empty or area.area <= 0:
        raise ScenarioError(
            f"field.headland_width = {headland_width} m leaves nothing to work: the field is "
            "smaller than its headland"
        )
    return area


def row_pieces(area: Polygon | MultiPolygon, width: float, angle: float) -> list[Piece]:
    """Row pieces along `angle`; the rows are centred so they cover the area's full width."""
    d, n = _frame(angle)
    coords = np.vstack([np.asarray(g.exterior.coords) for g in _polygons(area)])
    across, along = coords @ n, coords @ d
    lo, hi = float(across.min()), float(across.max())
    count = max(1, math.ceil((hi - lo) / width - 1e-6))  # tolerant of rotation round-off
    if count > MAX_ROWS:
        raise ScenarioError(
            f"the field is {hi - lo:.0f} m across: {count} rows of path.working_width = {width} m "
            f"exceed {MAX_ROWS} (is a local outline read as WGS84 degrees? set field.crs = 'local')"
        )
    first = lo + (hi - lo - (count - 1) * width) / 2
    a_lo, a_hi = float(along.min()) - 1.0, float(along.max()) + 1.0
    pieces = []
    for row in range(count):
        c = first + row * width
        line = LineString([_at(a_lo, c, d, n), _at(a_hi, c, d, n)])
        for part in _lines(area.intersection(line)):
            ends = np.asarray(part.coords) @ d
            a0, a1 = float(ends.min()), float(ends.max())
            if a1 - a0 >= MIN_PIECE_M:
                pieces.append(Piece(row, c, a0, a1))
    return pieces


def best_row_angle(area: Polygon | MultiPolygon, width: float) -> float:
    """Along one of the field's edges: fewest row pieces (turns), then the longest edge."""
    candidates: dict[float, float] = {}
    for poly in _polygons(area):
        xy = np.asarray(poly.exterior.coords)
        for p, q in itertools.pairwise(xy):
            length = float(np.hypot(*(q - p)))
            angle = round(math.atan2(q[1] - p[1], q[0] - p[0]) % math.pi, 9)
            candidates[angle] = max(candidates.get(angle, 0.0), length)
    ranked = sorted(candidates, key=lambda a: (len(row_pieces(area, width, a)), -candidates[a]))
    return ranked[0]


def plan_coverage(field: Polygon, spec: CoverageSpec) -> Coverage:
    """Rows and route of `field` (its interiors are the holes) under `spec`."""
    area = worked_area(field, spec.headland_width)
    if spec.row_angle_deg is None:
        angle = best_row_angle(area, spec.working_width)
    else:
        angle = math.radians(spec.row_angle_deg)
    pieces = row_pieces(area, spec.working_width, angle)
    if not pieces:
        raise ScenarioError(
            f"the field is smaller than one row: no row of at least {MIN_PIECE_M} m fits "
            f"(path.working_width = {spec.working_width} m, field.headland_width = "
            f"{spec.headland_width} m)"
        )
    _check_pattern(spec)
    keep_out = _keep_out(field, spec.headland_width)
    segments = _route(pieces, angle, spec, keep_out)
    return Coverage(area, tuple(pieces), tuple(segments), angle)


# -- the route ----------------------------------------------------------------------------------
def _check_pattern(spec: CoverageSpec) -> None:
    if spec.radius < spec.min_radius:
        raise ScenarioError(
            f"infeasible turn: path.turn_radius = {spec.radius:.3g} m is below the vehicle's "
            f"feasible minimum {spec.min_radius:.3g} m"
        )
    if spec.turn == "semicircle" and spec.working_width < 2 * spec.radius - 1e-9:
        raise ScenarioError(
            f"infeasible turn: path.turn = 'semicircle' between rows {spec.working_width:.3g} m "
            f"apart needs a radius of {spec.working_width / 2:.3g} m, below the feasible "
            f"{spec.radius:.3g} m; use turn = 'bulb', 'skip' or 'auto'"
        )


def _keep_out(field: Polygon, headland: float):
    """Where no turn may go: the holes; with a headland also everything outside the field."""
    holes = [Polygon(r) for r in field.interiors]
    region = shapely.union_all(holes) if holes else Polygon()
    if headland > 0:
        outside = shapely.box(*field.buffer(1e4).bounds).difference(Polygon(field.exterior))
        region = region.union(outside)
    return region.buffer(-1e-6) if not region.is_empty else region


Visit = tuple[Piece, bool, tuple | None]  # piece, driven along +d, the turn that led into it
SEARCH_BUDGET = 4000  # block orders tried before a field counts as unroutable


def _route(pieces: list[Piece], angle: float, spec: CoverageSpec, keep_out) -> list[Segment]:
    d, n = _frame(angle)
    router = _Router(d, n, spec, keep_out)
    plan = router.search(_group(pieces))
    if plan is None:
        x, y = router.stuck_at
        raise ScenarioError(
            f"infeasible turn: no clear turn of radius >= {spec.radius:.3g} m joins the rows "
            f"(stuck at the row end x = {x:.2f}, y = {y:.2f} m; holes or the field edge are in "
            "the way: widen the headland or change path.turn)"
        )
    return router.segments(plan)


class _Router:
    """Blocks in an order (depth-first, cheapest join first) whose joins are all clear."""

    def __init__(self, d: np.ndarray, n: np.ndarray, spec: CoverageSpec, keep_out) -> None:
        self.d, self.n, self.spec, self.keep_out = d, n, spec, keep_out
        self.budget = SEARCH_BUDGET
        self.stuck_at = (math.nan, math.nan)
        self._walks: dict = {}

    def search(self, blocks: list[list[Piece]]) -> list[Visit] | None:
        first = min((p for b in blocks for p in b), key=lambda p: (p.row, p.a0))
        starts = sorted(
            ((b, p, f) for b in blocks for p, f in _entries(b)),
            key=lambda e: (e[1] is not first, not e[2], e[1].row, e[1].a0),
        )
        for block, piece, forward in starts:
            walk = self._walk(block, piece, forward)
            if walk is not None:
                rest = [b for b in blocks if b is not block]
                plan = self._extend(walk, rest)
                if plan is not None:
                    return plan
        return None

    def _extend(self, plan: list[Visit], rest: list[list[Piece]]) -> list[Visit] | None:
        if not rest:
            return plan
        self.budget -= 1
        if self.budget < 0:
            return None
        current, forward, _ = plan[-1]
        options = []
        for block in rest:
            for piece, enter in _entries(block):
                turn = self._join(current, forward, piece, enter, within=False)
                if turn is not None:
                    options.append((_length(turn[1]), id(block), block, piece, enter, turn))
        if not options:
            self.stuck_at = tuple(self._end(current, forward))
        for *_, block, piece, enter, turn in sorted(options, key=lambda o: o[:2]):
            walk = self._walk(block, piece, enter)
            if walk is None:
                continue
            found = self._extend(
                [*plan, (piece, enter, turn), *walk[1:]], [b for b in rest if b is not block]
            )
            if found is not None:
                return found
        return None

    def _walk(self, block: list[Piece], piece: Piece, forward: bool) -> list[Visit] | None:
        """Through one block from `piece`: each time the cheapest clear turn to a piece left."""
        key = (id(block), piece, forward)
        if key not in self._walks:
            visits: list[Visit] = [(piece, forward, None)]
            todo = [p for p in block if p is not piece]
            while todo and visits is not None:
                current, fwd, _ = visits[-1]
                # The pattern's turns first; where it has none left (skip: the last rows), any.
                options = self._options(current, fwd, todo, within=True)
                options = options or self._options(current, fwd, todo, within=False)
                if not options:
                    self.stuck_at = tuple(self._end(current, fwd))
                    visits = None
                    break
                _, nxt, enter, turn = min(options, key=lambda o: o[0])
                visits.append((nxt, enter, turn))
                todo.remove(nxt)
            self._walks[key] = visits
        return self._walks[key]

    def _options(self, current: Piece, fwd: bool, todo: list[Piece], *, within: bool) -> list:
        options = []
        for nxt in todo:
            for enter in (True, False):
                turn = self._join(current, fwd, nxt, enter, within=within)
                if turn is not None:
                    options.append((_cost(turn[1], current, nxt, self.spec), nxt, enter, turn))
        return options

    def _join(self, cur: Piece, forward: bool, nxt: Piece, enter: bool, *, within: bool):
        end_a = cur.a1 if forward else cur.a0
        turn = _connect(cur, end_a, forward, nxt, enter, self.d, self.n, self.spec, within)
        return turn if turn is not None and _clear(turn[1], self.keep_out) else None

    def _end(self, piece: Piece, forward: bool) -> np.ndarray:
        return _at(piece.a1 if forward else piece.a0, piece.offset, self.d, self.n)

    def segments(self, plan: list[Visit]) -> list[Segment]:
        piece, forward, _ = plan[0]
        start = _at(piece.a0 if forward else piece.a1, piece.offset, self.d, self.n)
        out: list[Segment] = []
        for _, _, turn in plan[1:]:
            row_end, turn_segments, entry = turn
            out.append(Line(start, row_end, self.spec.v_straight))
            out += turn_segments
            start = entry
        piece, forward, _ = plan[-1]
        out.append(Line(start, self._end(piece, forward), self.spec.v_straight))
        return out


def _group(pieces: list[Piece]) -> list[list[Piece]]:
    block_of = _blocks(pieces)
    blocks: dict[int, list[Piece]] = {}
    for p in pieces:
        blocks.setdefault(block_of[p], []).append(p)
    return [sorted(b, key=lambda p: p.row) for b in blocks.values()]


def _entries(block: list[Piece]) -> list[tuple[Piece, bool]]:
    """Where a block can be entered: its lowest or highest row, either way along."""
    ends = [block[0]] if len(block) == 1 else [block[0], block[-1]]
    return [(p, f) for p in ends for f in (True, False)]


def _length(segments: list[Segment]) -> float:
    return sum(s.length for s in segments)


def _blocks(pieces: list[Piece]) -> dict[Piece, int]:
    """Block number of each piece: a piece joins the block below when exactly one piece of the
    row below overlaps it and it is the only piece overlapping that one."""

    def overlaps(a: Piece, b: Piece) -> bool:
        return min(a.a1, b.a1) - max(a.a0, b.a0) > 0

    block: dict[Piece, int] = {}
    by_row: dict[int, list[Piece]] = {}
    for p in pieces:
        by_row.setdefault(p.row, []).append(p)
    for row in sorted(by_row):
        below = by_row.get(row - 1, [])
        for p in by_row[row]:
            under = [b for b in below if overlaps(p, b)]
            if len(under) == 1 and sum(overlaps(q, under[0]) for q in by_row[row]) == 1:
                block[p] = block[under[0]]
            else:
                block[p] = len(set(block.values()))
    return block


def _connect(
    cur: Piece,
    end_a: float,
    forward: bool,
    nxt: Piece,
    enter_forward: bool,
    d: np.ndarray,
    n: np.ndarray,
    spec: CoverageSpec,
    within: bool,
):
    """(row end, turn segments, next row start) or None when the pattern forbids it. Inside a
    block the pattern rules; between blocks any feasible turn goes."""
    spacing = nxt.offset - cur.offset
    heading = d if forward else -d
    u_ok = (
        enter_forward != forward
        and abs(spacing) >= 2 * spec.radius - 1e-9
        and spec.turn != "bulb"
        and (not within or spec.turn != "semicircle" or nxt.row - cur.row in (-1, 1))
    )
    nxt_start = nxt.a0 if enter_forward else nxt.a1
    if u_ok:
        # Line both row ends up (outside the worked area), then turn.
        aligned = max(end_a, nxt_start) if forward else min(end_a, nxt_start)
        row_end = _at(aligned, cur.offset, d, n)
        radius = spec.turn_radius if spec.turn_radius is not None else abs(spacing) / 2
        left = spacing * float(heading[0] * n[1] - heading[1] * n[0]) > 0
        turn = u_turn(
            row_end, heading, abs(spacing) if left else -abs(spacing), radius, spec.v_turn
        )
        segs: list[Segment] = list(turn)
        turn_end = _at(aligned, nxt.offset, d, n)
        if abs(aligned - nxt_start) < MIN_LINE_M:  # ends line up (to projection noise)
            return row_end, segs, turn_end
        entry = _at(nxt_start, nxt.offset, d, n)
        segs.append(Line(turn_end, entry, spec.v_turn, label=TURN))
        return row_end, segs, entry
    neighbours = abs(nxt.row - cur.row) == 1
    if within and spec.turn in ("semicircle", "skip") and neighbours:
        return None  # these patterns never bulb between neighbouring rows
    row_end = _at(end_a, cur.offset, d, n)
    entry = _at(nxt_start, nxt.offset, d, n)
    goal_heading = d if enter_forward else -d
    h0 = math.atan2(heading[1], heading[0])
    h1 = math.atan2(goal_heading[1], goal_heading[0])
    try:
        segs = dubins(row_end, h0, entry, h1, spec.radius, spec.v_turn, label=TURN)
    except ValueError:
        return None
    return row_end, segs, entry


def _cost(turn: list[Segment], cur: Piece, nxt: Piece, spec: CoverageSpec) -> float:
    """Turn length plus a penalty per row skipped more or less than the pattern wants: 'skip'
    wants the nearest row a U-turn reaches, the others the next row (bulb if need be)."""
    jump = abs(nxt.row - cur.row)
    if spec.turn == "skip":
        wanted, weight = math.ceil(2 * spec.radius / spec.working_width - 1e-9), 5.0
    else:
        wanted, weight = 1, 100.0
    return sum(s.length for s in turn) + weight * spec.working_width * abs(jump - wanted)


def _clear(turn: list[Segment], keep_out) -> bool:
    if keep_out.is_empty:
        return True
    points = np.vstack([s.point(np.linspace(0.0, s.length, 20)) for s in turn])
    return not LineString(points).intersects(keep_out)


# -- small helpers ------------------------------------------------------------------------------
def _frame(angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Row direction d and its left normal n; exact for angle 0 (the paper's rows)."""
    d = np.array([math.cos(angle), math.sin(angle)])
    return d, np.array([-d[1], d[0]])


def _at(a: float, c: float, d: np.ndarray, n: np.ndarray) -> np.ndarray:
    return a * d + c * n


def _polygons(geom) -> list[Polygon]:
    return list(geom.geoms) if isinstance(geom, MultiPolygon) else [geom]


def _lines(geom) -> list[LineString]:
    if geom.is_empty:
        return []
    if isinstance(geom, LineString):
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, LineString)]


__all__ = ["STRAIGHT", "TURN_PATTERNS", "Coverage", "CoverageSpec", "Piece", "plan_coverage"]
