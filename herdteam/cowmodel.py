"""The 2008 cow-movement algorithm as pure, vectorised numpy functions.

Shared by the fake server (``fake_massim.core``), which moves the cows with it, and by the
learning agents, which use it to *predict* cow moves from what they believe the board is.

The model (scenario document section 1.7, protocol document section 5, and the observed
server, see ``real-server-notes.md``): a cow sums, over the cells of the square of width
``sight`` around it (its own cell excluded, off-grid cells ignored), the unit vector to the
cell times the cell's weight::

    agent                                   -> w(agent)        (-200)
    cow within Chebyshev distance private//2 -> w(cowprivate)  (-5)
    cow farther away                        -> w(cow)          (5)
    obstacle (tree)                         -> w(tree) = -w(empty)
    empty or corral                         -> w(empty)        (1)

A cell holding several things takes the first that applies in that order (the server's
``weight`` method). A vector shorter than 0.01 means "stay"; otherwise its direction picks one
of eight 45-degree sectors, by one of two rules (:class:`SectorRule`):

- ``SERVER``, what a real MASSIM server does (``GridSimulationCowAgent.makeStep``): no
  rounding; ``s = |v_y| / |v|``; ``s <= 0.382683`` moves along x (east if ``v_x > 0``, else
  west), ``s >= 0.923879`` along y (north if ``v_y < 0``, else south), anything between
  diagonally. The two constants are sin 22.5 and sin 67.5 cut to six decimals.
- ``DOCUMENTS``, the 2008 documents read literally: the components are first truncated to two
  decimals ("number precision of two digits after decimal point without rounding"), then the
  angle, counter-clockwise from east with y growing *south*, picks the sector, east being
  [-22.5, 22.5).

The two differ only for vectors within a hundredth of a sector boundary.

A cow whose wanted cell is taken (agent, cow, obstacle, off-grid) draws uniformly among its
free neighbours and staying; the real server misspells the three westward names, so there
a drawn westward move leaves the cow where it is (:func:`blocked_draw_probabilities`, which
the simulator draws from, and the same in whole counts, :func:`blocked_draw_ways`, with
which the push predictor weighs an agent's moves).

Grids are indexed ``[x, y]`` (x the column, y the row), like the server's ``board[x][y]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TypeVar

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.errors import ConfigError
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]
_T = TypeVar("_T", bound=np.generic)

#: Below this length the vector counts as zero and the cow stays (the server's ``hyp < 0.01``).
MIN_LENGTH = 0.01

#: A cell's neighbours: the moves of ``ALL_DIRECTIONS`` but skip.
N_NEIGHBOURS = 8

# Bit codes of the generic cell-code grid used by :func:`cow_vectors`.
CODE_OBSTACLE = 1
CODE_COW = 2
CODE_AGENT = 4
CODE_OFFGRID = 8


def _check_range(name: str, value: float, lo: float, hi: float, strict: bool) -> None:
    """Signs are always enforced; the documented ranges only when ``strict``."""
    if not math.isfinite(value):
        raise ConfigError(f"cow weight {name}: must be a finite number, got {value!r}")
    sign_ok = value > 0 if lo > 0 else value < 0
    if not sign_ok:
        want = "positive" if lo > 0 else "negative"
        raise ConfigError(f"cow weight {name}: must be {want}, got {value!r}")
    if strict and not (min(lo, hi) <= value <= max(lo, hi)):
        raise ConfigError(
            f"cow weight {name}: {value!r} is outside the documented range [{lo}, {hi}] "
            "(pass strict=False to allow it)"
        )


@dataclass(frozen=True, slots=True)
class CowWeights:
    """Weights and ranges of the cow algorithm, checked against the documents.

    ``sight`` and ``private`` are square *widths* (odd): 9 means the cow sees 4 cells each
    way, 3 means cows at Chebyshev distance 1 are "too close". ``strict`` enforces the ranges
    of the protocol document's section 5; the signs and ``obstacle == -empty`` always hold.
    """

    agent: float = -200.0
    cow_attract: float = 5.0
    cow_scare: float = -5.0
    empty: float = 1.0
    obstacle: float = -1.0
    sight: int = 9
    private: int = 3
    strict: bool = True

    def __post_init__(self) -> None:
        _check_range("agent", self.agent, -100.0, -300.0, self.strict)
        _check_range("cow_attract", self.cow_attract, 1.0, 10.0, self.strict)
        _check_range("cow_scare", self.cow_scare, -1.0, -10.0, self.strict)
        _check_range("empty", self.empty, 1.0, 10.0, self.strict)
        _check_range("obstacle", self.obstacle, -1.0, -10.0, False)
        if self.obstacle != -self.empty:
            raise ConfigError(
                f"cow weight obstacle: must equal -empty (w(tree) = -w(empty)), "
                f"got obstacle={self.obstacle!r}, empty={self.empty!r}"
            )
        if self.strict and abs(self.cow_attract) >= abs(self.agent):
            raise ConfigError("cow weight cow_attract: |w(cow)| must be below |w(agent)|")
        for name, width in (("sight", self.sight), ("private", self.private)):
            if isinstance(width, bool) or not isinstance(width, int) or width < 1 or width % 2 == 0:
                raise ConfigError(f"cow weight {name}: must be an odd positive int, got {width!r}")
        if self.private > self.sight:
            raise ConfigError(
                f"cow weight private: {self.private} is wider than sight {self.sight}"
            )

    @property
    def radius(self) -> int:
        """How many cells the cow sees each way (4 for a 9-wide square)."""
        return self.sight // 2

    @property
    def private_radius(self) -> int:
        return self.private // 2

    @property
    def kernel(self) -> SightKernel:
        """The sight square's offsets and unit vectors (built once per distinct weights)."""
        return SightKernel.build(self)


# slots=True dataclasses have no __dict__ for functools.cached_property; keep a side cache.
_KERNELS: dict[CowWeights, SightKernel] = {}


def _split_square(r2: int) -> tuple[int, int]:
    """(m, s) with r2 = m * m * s and s square-free: sqrt(r2) = m * sqrt(s)."""
    m = math.isqrt(r2)
    while r2 % (m * m):
        m -= 1
    return m, r2 // (m * m)


@dataclass(frozen=True, slots=True, eq=False)
class SightKernel:
    """The sight square, flattened x outer / y inner like the server's loops.

    A cow's vector sums ``w_i * d_i / |d_i|`` over the cells of the square. The lengths
    ``|d_i|`` are ``m * sqrt(s)`` with ``s`` square-free (1, 2, 5, 10, 13, 17 for a 9-wide
    square), so the vector is ``sum_g C_g / (L * sqrt(s_g))`` with *integer* coefficients
    ``C_g = sum_{i in g} w_i * d_i * L / m_i`` (``L`` the least common multiple of the
    ``m``): ``coefficients`` holds ``d_i * L / m_i`` in the columns of its group
    (``(S*S, 2G)``, x and y per group), ``scales`` the ``1 / (L * sqrt(s_g))``. With
    integer weights the coefficients are exact in any summation order (a BLAS product of
    integer-valued floats is exact below 2^53), so the vector is the same bits on every
    machine; only the final ``G`` products and sums round, in a fixed order. The cow's
    own cell is ``(0, 0)`` and adds nothing; ``near`` marks the private square.
    """

    dx: IntArray
    dy: IntArray
    coefficients: FloatArray  # (S*S, 2G), integer-valued
    scales: FloatArray  # (G,)
    near: BoolArray  # (S*S,)
    radius: int

    @property
    def width(self) -> int:
        return 2 * self.radius + 1

    @property
    def groups(self) -> int:
        return len(self.scales)

    @staticmethod
    def build(weights: CowWeights) -> SightKernel:
        cached = _KERNELS.get(weights)
        if cached is not None:
            return cached
        kernel = SightKernel.of_radius(weights.radius, weights.private_radius)
        _KERNELS[weights] = kernel
        return kernel

    @staticmethod
    def of_radius(r: int, private_radius: int) -> SightKernel:
        gx, gy = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
        dx, dy = gx.ravel().astype(np.intp), gy.ravel().astype(np.intp)
        splits = [
            _split_square(int(a * a + b * b)) if a or b else (1, 0)
            for a, b in zip(dx.tolist(), dy.tolist(), strict=True)
        ]
        roots = sorted({sf for _, sf in splits if sf})
        lcm = math.lcm(*(m for m, sf in splits if sf)) if roots else 1
        coeff = np.zeros((len(dx), 2 * len(roots)))
        for i, (m, sf) in enumerate(splits):
            if sf:
                g = roots.index(sf)
                coeff[i, 2 * g] = dx[i] * (lcm // m)
                coeff[i, 2 * g + 1] = dy[i] * (lcm // m)
        scales = np.array([1.0 / (lcm * math.sqrt(sf)) for sf in roots])
        near = np.maximum(np.abs(dx), np.abs(dy)) <= private_radius
        kernel = SightKernel(dx, dy, coeff, scales, near, r)
        for arr in (dx, dy, coeff, scales, near):
            arr.flags.writeable = False
        return kernel

    def combine(self, coefficients: FloatArray) -> FloatArray:
        """Vectors (n, 2) from integer coefficients (n, 2G): the group sums, in order."""
        c = coefficients.reshape(len(coefficients), -1, 2)
        s = self.scales
        v = c[:, 0] * s[0]
        for g in range(1, len(s)):
            v += c[:, g] * s[g]
        return numerics.rounding_np(v)


def _read_only(a: npt.NDArray[_T]) -> npt.NDArray[_T]:
    """A read-only contiguous copy (numba compiles once per set of flags)."""
    out = np.array(a, copy=True, order="C")
    out.flags.writeable = False
    return out


CompiledTables = tuple[
    IntArray, IntArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, IntArray
]


def compiled_tables(sight: BoardSight, weights: CowWeights) -> CompiledTables:
    """The cow model as the compiled mappers read it (``herdteam.kernels.CowTables``):
    the sight's flat tables (:meth:`BoardSight.flat_tables`), the agent's pull per offset
    up to the cow sight + 2 each way (:func:`pull_coefficients`, the agent's weight less
    an empty cell's), the sight kernel's scales and the server's sector rule
    (:func:`server_sector_tables`); all read-only."""
    offsets, near_add, table, coefficients = sight.flat_tables()
    pull = pull_coefficients(sight.kernel, weights.agent - weights.empty, weights.radius + 2)
    sector, sector_table = server_sector_tables()
    return offsets, near_add, table, coefficients, pull, sight.kernel.scales, sector, sector_table


def exact_products(table: FloatArray, kernel: SightKernel) -> bool:
    """Are the coefficient sums over ``table``'s weights exact in floats (integer weights
    and sums below 2^53)? Then a BLAS product gives them bit for bit on every machine."""
    integral = bool(np.all(np.floor(table) == table))
    column = np.abs(kernel.coefficients).sum(axis=0).max(initial=0.0)
    bound = float(np.abs(table).max(initial=0.0)) * float(column)
    return integral and bound < 2.0**52


_PULLS: dict[tuple[SightKernel, float, int], FloatArray] = {}


def pull_coefficients(kernel: SightKernel, weight: float, reach: int) -> FloatArray:
    """What a thing of ``weight`` at integer offset d from a cow adds to the cow's
    coefficients (:class:`SightKernel`), for every offset up to ``reach`` each way:
    ``(2 reach + 1, 2 reach + 1, 2G)``, indexed by offset + reach; zero where the cow does
    not see the cell (beyond its sight radius) and on the cow's own cell. Integer-valued
    for an integer weight, so sums of these and of :meth:`BoardSight.coefficients` are
    exact."""
    key = (kernel, float(weight), reach)
    got = _PULLS.get(key)
    if got is None:
        side = 2 * reach + 1
        r, w = kernel.radius, kernel.width
        got = np.zeros((side, side, kernel.coefficients.shape[1]))
        lo = reach - r
        got[lo : lo + w, lo : lo + w] = (weight * kernel.coefficients).reshape(w, w, -1)
        got.flags.writeable = False
        _PULLS[key] = got
    return got


def weight_tables(
    weights: CowWeights,
    *,
    size: int,
    agent_bits: int,
    cow_bits: int,
    obstacle_bits: int,
    offgrid_bits: int,
) -> tuple[FloatArray, FloatArray]:
    """Look-up tables code -> weight (far cows, near cows) for any bit-coded board.

    A code with any ``offgrid_bits`` weighs 0 (off-grid cells are ignored); otherwise agent
    beats cow beats obstacle beats empty, as in the server. Everything else (corral bits,
    team bits) counts as empty.
    """
    codes = np.arange(size)
    far = np.full(size, weights.empty)
    far[(codes & obstacle_bits) != 0] = weights.obstacle
    near = far.copy()
    is_cow = (codes & cow_bits) != 0
    far[is_cow] = weights.cow_attract
    near[is_cow] = weights.cow_scare
    for table in (far, near):
        table[(codes & agent_bits) != 0] = weights.agent
        table[(codes & offgrid_bits) != 0] = 0.0
    return far, near


#: Cows per block in :meth:`BoardSight.coefficients`: OpenBLAS runs a product of more than
#: 2^18 multiply-adds (about 270 cows of a 9-wide sight) on several threads, which on
#: shared cores costs milliseconds instead of a tenth of one, and a block's temporaries
#: stay in the cache. Each cow's sums are exact (or in a fixed order) either way.
_BLOCK_ROWS = 256


class BoardSight:
    """Gathers the sight squares of many cows at once on one padded, bit-coded board.

    ``padded`` is an ``[x, y]`` code board with ``pad >= radius`` off-grid cells around the
    grid (codes that weigh 0 in ``far``/``near``). It reads the board flat, a view that stays
    valid while the board is changed in place, so the simulator keeps one per batch of worlds
    (their boards stacked along x into one tall board).
    Near and far weights share one table: near cells look up ``code + len(far)``.
    """

    def __init__(
        self,
        padded: npt.NDArray[np.uint8],
        pad: int,
        kernel: SightKernel | CowWeights,
        far: FloatArray,
        near: FloatArray,
    ) -> None:
        if isinstance(kernel, CowWeights):
            kernel = kernel.kernel
        if pad < kernel.radius:
            raise ValueError(f"pad {pad} is smaller than the cow sight radius {kernel.radius}")
        if len(far) != len(near) or len(far) > 128:
            raise ValueError("far and near tables must have the same size, at most 128")
        # the flat board (a view: it follows the board's changes) and the sight square's
        # flat offsets from a cow's cell, x outer / y inner as the kernel's cells
        self._flat = padded.reshape(-1)
        if not np.shares_memory(self._flat, padded):
            raise ValueError("the padded board must be contiguous (the sight reads it flat)")
        self._pad = pad
        self._rows = padded.shape[1]
        r = kernel.radius
        span = np.arange(-r, r + 1, dtype=np.intp)
        self._offsets = (span[:, None] * self._rows + span[None, :]).reshape(1, -1)
        self._table = np.concatenate([far, near])
        self._near_add = np.where(kernel.near, len(far), 0).astype(np.uint8)
        self._near_intp = self._near_add.astype(np.intp).reshape(1, -1)
        self.kernel = kernel
        self._cells = kernel.width * kernel.width
        self._exact = exact_products(self._table, kernel)
        self._flat_tables: tuple[IntArray, IntArray, FloatArray, FloatArray] | None = None

    @property
    def exact(self) -> bool:
        """Are the coefficient sums exact in floats (:func:`exact_products`)? Then any
        order of summing gives them, a compiled loop's too."""
        return self._exact

    def flat_tables(
        self,
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
        """For a compiled caller: the sight square's flat offsets from a cow's flat cell,
        each cell's addend into the weight table (near or far), the weight table and the
        kernel's coefficients (read-only, contiguous; made once)."""
        got = self._flat_tables
        if got is None:
            got = self._flat_tables = (
                _read_only(self._offsets.reshape(-1)),
                _read_only(self._near_intp.reshape(-1)),
                _read_only(self._table),
                _read_only(self.kernel.coefficients),
            )
        return got

    def coefficients(self, xs: IntArray, ys: IntArray) -> FloatArray:
        """The integer coefficients (n, 2G) of the cows' vectors (:class:`SightKernel`)."""
        n = len(xs)
        if n <= _BLOCK_ROWS:
            return self._block(xs, ys)
        out = np.empty((n, self.kernel.coefficients.shape[1]))
        for i in range(0, n, _BLOCK_ROWS):  # many cows (a batch of games): in blocks
            out[i : i + _BLOCK_ROWS] = self._block(xs[i : i + _BLOCK_ROWS], ys[i : i + _BLOCK_ROWS])
        return out

    def _block(self, xs: IntArray, ys: IntArray) -> FloatArray:
        # the sight squares' codes by one flat gather (a fancy index of the window view
        # is slower), then the weights of (code, near) from the table; indices as intp:
        # take() casts uint8 indices through a slow buffered loop once they exceed its buffer
        base = (xs + self._pad) * self._rows + (ys + self._pad)
        codes = self._flat.take(base[:, None] + self._offsets).astype(np.intp)
        codes += self._near_intp
        w = self._table.take(codes)
        k = self.kernel.coefficients
        if self._exact:
            return w @ k  # exact: integer-valued operands, sums below 2^53 (exact_products)
        # Non-integer weights: a fixed-order sum (numpy's reduction), never BLAS.
        out: FloatArray = (w[:, :, None] * k[None, :, :]).sum(axis=1)
        return out

    def vectors(self, xs: IntArray, ys: IntArray) -> FloatArray:
        """Weighted vectors (n, 2) of the cows at grid cells (xs, ys)."""
        return self.kernel.combine(self.coefficients(xs, ys))


def vectors_from_codes(
    padded: npt.NDArray[np.uint8],
    pad: int,
    xs: IntArray,
    ys: IntArray,
    kernel: SightKernel | CowWeights,
    far: FloatArray,
    near: FloatArray,
) -> FloatArray:
    """Weighted vectors (n, 2) of the cows at (xs, ys) on a padded code board.

    A one-off :class:`BoardSight` query; keep a BoardSight when asking every step.
    """
    return BoardSight(padded, pad, kernel, far, near).vectors(xs, ys)


def cow_vectors(
    positions: npt.ArrayLike,
    obstacles: npt.ArrayLike,
    agents: npt.ArrayLike,
    cows: npt.ArrayLike,
    weights: CowWeights | None = None,
) -> FloatArray:
    """Weighted vectors (n, 2) for the cows at ``positions`` ((n, 2) of x, y).

    ``obstacles``, ``agents`` and ``cows`` are same-shaped ``[x, y]`` grids (bool, or ints
    read as "non-zero"). A cow's own cell is excluded whatever it holds.
    """
    w = weights or CowWeights()
    kernel = w.kernel
    obst = np.asarray(obstacles) != 0
    codes = (
        obst.astype(np.uint8) * CODE_OBSTACLE
        | (np.asarray(cows) != 0).astype(np.uint8) * CODE_COW
        | (np.asarray(agents) != 0).astype(np.uint8) * CODE_AGENT
    ).astype(np.uint8)
    r = kernel.radius
    padded = np.pad(codes, r, constant_values=CODE_OFFGRID)
    far, near = weight_tables(
        w,
        size=16,
        agent_bits=CODE_AGENT,
        cow_bits=CODE_COW,
        obstacle_bits=CODE_OBSTACLE,
        offgrid_bits=CODE_OFFGRID,
    )
    pos = np.asarray(positions, dtype=np.intp).reshape(-1, 2)
    if len(pos) and (
        (pos < 0).any() or (pos[:, 0] >= obst.shape[0]).any() or (pos[:, 1] >= obst.shape[1]).any()
    ):
        raise ValueError("cow positions must lie inside the grid")
    return vectors_from_codes(padded, r, pos[:, 0], pos[:, 1], kernel, far, near)


def hundredths(vectors: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Components in whole hundredths, cut towards zero (no rounding).

    Scaling by 100 first rounds at the 1e-6 level so that float noise such as
    0.29 * 100 == 28.999999999999996 does not lose a hundredth.
    """
    v = np.asarray(vectors, dtype=np.float64)
    return np.trunc(np.round(v * 100.0, 6)).astype(np.int64)


def truncate2(vectors: npt.ArrayLike) -> FloatArray:
    """Cut components to two decimals towards zero (no rounding): :func:`hundredths` / 100."""
    out: FloatArray = hundredths(vectors) / 100.0
    return out


class SectorRule(Enum):
    """How a cow's weighted vector becomes one of the eight moves (see the module docstring)."""

    SERVER = "server"
    DOCUMENTS = "documents"


#: sin 22.5 and sin 67.5 degrees as the real server writes them (six decimals, cut).
_SIN_LOW = 0.382683
_SIN_HIGH = 0.923879
# Direction indices into ALL_DIRECTIONS (skip, then east counter-clockwise).
_E, _NE, _N, _NW, _W, _SW, _S, _SE = range(1, 9)


# The server's sector per (east, north, kind) code: east + 2 * north + 4 * kind, kind 0
# along x (sin <= sin 22.5), 1 along y (sin >= sin 67.5), 2 diagonal (also sin NaN).
_TINY = float(np.finfo(np.float64).smallest_subnormal)
_SERVER_TABLE = np.array([_W, _E, _W, _E, _S, _S, _N, _N, _SW, _SE, _NW, _NE], dtype=np.intp)
_SECTOR_CONSTANTS = np.array([_SIN_LOW, _SIN_HIGH, _TINY, MIN_LENGTH])
for _table in (_SERVER_TABLE, _SECTOR_CONSTANTS):
    _table.flags.writeable = False


def _server_sectors(v: FloatArray, hyp: FloatArray | None = None) -> IntArray:
    """The server's ``makeStep`` sector choice for non-zero vectors (n, 2).

    ``hyp``: their lengths, if known (then zero vectors get an arbitrary sector: the
    caller makes them skips). One table look-up instead of a chain of
    ``np.where`` (the simulator and the action mapper call it every step).
    """
    vx, vy = v[:, 0], v[:, 1]
    if hyp is None:
        with np.errstate(invalid="ignore", divide="ignore"):
            sin = np.abs(vy) / np.sqrt(vx * vx + vy * vy)
    else:
        # Only the zero vector has hyp 0, and the caller makes it a skip whatever its
        # sector: divide by the smallest positive float there instead (no warning, and
        # every other quotient unchanged).
        sin = np.abs(vy) / np.maximum(hyp, _TINY)
    code = (vx > 0).view(np.uint8) + ((vy < 0).view(np.uint8) << 1)
    code += np.uint8(8)
    code -= (sin <= _SIN_LOW).view(np.uint8) << 3
    code -= (sin >= _SIN_HIGH).view(np.uint8) << 2
    return _SERVER_TABLE.take(code)


def _document_sectors(v: FloatArray) -> IntArray:
    """The documents' rule: components cut to two decimals, then 45-degree sectors.

    With y growing south the angle is atan2(-y, x), east being [-22.5, 22.5). The cut
    components are whole hundredths ``(a, b)``, and a sector boundary has slope tan 22.5 =
    sqrt 2 - 1 or tan 67.5 = sqrt 2 + 1, irrational: no two-decimal vector lies on one,
    and the side is decided exactly in integers (``|b| < |a| tan 22.5`` iff ``(|a| +
    |b|)^2 < 2 a^2``), so the same table as the server's rule applies."""
    t = hundredths(v)
    a, b = np.abs(t[:, 0]), np.abs(t[:, 1])
    along_x = (a + b) ** 2 < 2 * a * a
    along_y = (b > a) & ((b - a) ** 2 > 2 * a * a)
    code = (t[:, 0] > 0).view(np.uint8) + ((t[:, 1] < 0).view(np.uint8) << 1)
    code += np.uint8(8)
    code -= along_x.view(np.uint8) << 3
    code -= along_y.view(np.uint8) << 2
    sector = _SERVER_TABLE.take(code)
    return np.where(t.any(axis=1), sector, 0)


def direction_indices(vectors: npt.ArrayLike, rule: SectorRule = SectorRule.SERVER) -> IntArray:
    """Index into :data:`ALL_DIRECTIONS` (0 = skip, 1..8 = east counter-clockwise) per vector."""
    raw = np.asarray(vectors, dtype=np.float64).reshape(-1, 2)
    hyp = np.sqrt(raw[:, 0] * raw[:, 0] + raw[:, 1] * raw[:, 1])
    sector = _server_sectors(raw, hyp) if rule is SectorRule.SERVER else _document_sectors(raw)
    # sector 0 (the documents' rule for a vector cut to zero) is a skip too
    sector[hyp < MIN_LENGTH] = 0
    return sector


def direction_of(vector: npt.ArrayLike, rule: SectorRule = SectorRule.SERVER) -> Direction:
    """The compass move a cow makes for one weighted vector (x, y), y growing south."""
    return ALL_DIRECTIONS[int(direction_indices(np.asarray(vector).reshape(1, 2), rule)[0])]


def predict_directions(
    positions: npt.ArrayLike,
    obstacles: npt.ArrayLike,
    agents: npt.ArrayLike,
    cows: npt.ArrayLike,
    weights: CowWeights | None = None,
    rule: SectorRule = SectorRule.SERVER,
) -> list[Direction]:
    """Preferred move of each cow (before blocking), from the given belief of the board."""
    idx = direction_indices(cow_vectors(positions, obstacles, agents, cows, weights), rule)
    return [ALL_DIRECTIONS[i] for i in idx.tolist()]


#: (dx, dy) per entry of :data:`ALL_DIRECTIONS`, as an array for vectorised moves.
DIRECTION_OFFSETS: npt.NDArray[np.intp] = np.array(
    [d.offset for d in ALL_DIRECTIONS], dtype=np.intp
)
DIRECTION_OFFSETS.flags.writeable = False
#: Its two columns, each contiguous int64 and read-only (for compiled callers: numba
#: compiles once per layout and writability).
DIRECTION_XS: npt.NDArray[np.int64] = np.ascontiguousarray(DIRECTION_OFFSETS[:, 0], np.int64)
DIRECTION_YS: npt.NDArray[np.int64] = np.ascontiguousarray(DIRECTION_OFFSETS[:, 1], np.int64)
DIRECTION_XS.flags.writeable = DIRECTION_YS.flags.writeable = False

#: Per entry of :data:`ALL_DIRECTIONS`: the westward moves, whose names the real server
#: misspells in a blocked cow's draw ("weast", "southweast", "northweast").
WESTWARD: BoolArray = np.array(["WEST" in d.name for d in ALL_DIRECTIONS], dtype=np.bool_)
WESTWARD.flags.writeable = False


def _ways_of(mask: BoolArray, west_bug: bool) -> tuple[IntArray, IntArray]:
    """The rule of :func:`blocked_draw_ways` for free-neighbour masks (n, 8)."""
    ways = np.empty((len(mask), N_NEIGHBOURS + 1), dtype=np.intp)
    ways[:, 1:] = mask
    ways[:, 0] = 1
    if west_bug:
        west = WESTWARD[1:]
        ways[:, 0] += mask[:, west].sum(axis=1)  # a misspelt westward name: the cow stays
        ways[:, 1:][:, west] = 0
    total: IntArray = mask.sum(axis=1, dtype=np.intp) + 1
    return ways, total


# The rule tabulated for the 256 masks (bit k of the code: neighbour k free), per west bug.
_MASKS = (np.arange(256)[:, None] >> np.arange(N_NEIGHBOURS) & 1).astype(np.bool_)
_WAYS = {bug: _ways_of(_MASKS, bug)[0] for bug in (False, True)}
_TOTALS = _ways_of(_MASKS, False)[1]
_PROBS = {bug: _WAYS[bug] * (1.0 / _TOTALS)[:, None] for bug in (False, True)}
for _table in (_MASKS, _TOTALS, *_WAYS.values(), *_PROBS.values()):
    _table.flags.writeable = False


def _mask_codes(free: npt.ArrayLike) -> npt.NDArray[np.uint8]:
    mask = np.asarray(free)
    if mask.dtype != np.bool_:
        mask = mask.astype(np.bool_)
    if mask.shape[-1:] != (N_NEIGHBOURS,):
        raise ValueError(f"free: last axis must be the {N_NEIGHBOURS} neighbours, got {mask.shape}")
    codes: npt.NDArray[np.uint8] = np.packbits(mask, axis=-1, bitorder="little")[..., 0]
    return codes


def blocked_draw_ways(free: npt.ArrayLike, west_bug: bool) -> tuple[IntArray, IntArray]:
    """A blocked cow's draw as counts of equally likely outcomes.

    A cow whose wanted cell is taken draws uniformly among its free neighbours and
    staying; with ``west_bug`` (the real server's rules) a drawn westward move matches no
    move and leaves the cow where it is. ``free`` (..., 8) says which neighbours (the
    moves ``ALL_DIRECTIONS[1:]``) are free. Returns ``ways`` (..., 9), how many of the
    draws end in each move (column 0: the cow stays), and ``total`` (...), the number of
    draws (free neighbours + 1): the probabilities are ``ways / total``. In whole
    numbers, so a caller's expectation over them rounds only where it divides.
    """
    codes = _mask_codes(free)
    return _WAYS[bool(west_bug)][codes], _TOTALS[codes]


def blocked_draw_tables(west_bug: bool) -> tuple[IntArray, IntArray]:
    """:func:`blocked_draw_ways` as its tables, for a compiled caller: ``ways`` (256, 9)
    and ``total`` (256,) by the free-neighbour code (bit k: neighbour k + 1 free)."""
    return _WAYS[bool(west_bug)], _TOTALS


def server_sector_tables() -> tuple[FloatArray, IntArray]:
    """The server's sector rule (:func:`direction_indices`) as its constants, for a
    compiled caller: (sin 22.5, sin 67.5, the smallest positive float, ``MIN_LENGTH``)
    and the sector per code (east + 2 north + 8 - 8 along x - 4 along y); both read-only."""
    return _SECTOR_CONSTANTS, _SERVER_TABLE


def blocked_draw_probabilities(free: npt.ArrayLike, west_bug: bool) -> FloatArray:
    """(..., 9) probabilities of a blocked cow's moves (column 0: it stays), from the
    free-neighbour mask (..., 8) and the server's west bug: ``ways * (1 / total)`` of
    :func:`blocked_draw_ways`."""
    out: FloatArray = _PROBS[bool(west_bug)][_mask_codes(free)]
    return out


__all__ = [
    "CODE_AGENT",
    "CODE_COW",
    "CODE_OBSTACLE",
    "CODE_OFFGRID",
    "DIRECTION_OFFSETS",
    "MIN_LENGTH",
    "N_NEIGHBOURS",
    "WESTWARD",
    "BoardSight",
    "CowWeights",
    "SectorRule",
    "SightKernel",
    "blocked_draw_probabilities",
    "blocked_draw_ways",
    "cow_vectors",
    "direction_indices",
    "direction_of",
    "predict_directions",
    "pull_coefficients",
    "truncate2",
    "vectors_from_codes",
    "weight_tables",
]
