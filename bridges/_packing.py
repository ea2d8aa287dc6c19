"""The Packing model: sphere centres and radii, lateral periodicity, floor, fixed base grains.

A :class:`Packing` is the plain-data hand-off between every stage of the pipeline
(simulation, segmentation, user files -> contacts -> supports -> bridges). It is validated
once, on construction, so that later stages can trust its arrays.
"""

from __future__ import annotations

import os
import warnings

import numpy as np
from scipy.spatial import cKDTree

from bridges import _lammps, _packing_io
from bridges import _validate as check
from bridges._geometry import sphere_box_volume

__all__ = ["Packing", "check_packing", "load", "read_lammps_dump"]

_MIN_REGION_DIAMETERS = 2.0
# Deepest overlap a packing may have, as a fraction of the smaller diameter of the pair:
# measured packings overlap by their coordinate error (about 1 % of a diameter), simulations
# by rounding; half a diameter is no packing but duplicated or corrupt rows.
MAX_OVERLAP = 0.5
# Each grain is checked against this many nearest centres: enough for any real packing, and
# linear in N however many rows are duplicated.
_OVERLAP_NEIGHBOURS = 8
DEEP_OVERLAPS = ("refuse", "drop", "allow")


def _span(lo: np.ndarray, hi: np.ndarray) -> str:
    return " x ".join(f"[{a:.4g}, {b:.4g}]" for a, b in zip(lo, hi, strict=True))


def _first_bad(mask: np.ndarray) -> int:
    """Index of the first grain flagged in a (N,) or (N, k) boolean mask."""
    rows = np.flatnonzero(mask.reshape(len(mask), -1).any(axis=1))
    return int(rows[0])


def _lengths(values, requirement: str) -> np.ndarray:
    """``values`` as a float64 array, or ValueError starting with ``requirement``.

    Booleans and complex numbers are refused rather than cast: True would become a length
    of 1 and a complex centre would lose its imaginary part, silently.
    """
    try:
        array = np.asarray(values)
        if array.dtype.kind in "bc":
            raise ValueError(f"got {array.dtype} values")
        return np.array(array, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{requirement}: {error}") from None


class Packing:
    """Spheres in 3D, with optional lateral periodicity, floor and fixed base grains.

    Parameters
    ----------
    centres : array_like, shape (N, 3)
        Sphere centres ``(x, y, z)``, z pointing up (against gravity).
    radii : array_like, shape (N,) or scalar
        Sphere radii, strictly positive; a scalar is used for every grain.
    box : (float, float) or None, optional
        Lateral box lengths ``(Lx, Ly)``: the packing is periodic in x and y, and centres are
        wrapped into ``[0, Lx) x [0, Ly)``. ``None`` (default) means no periodicity, as for
        measured data.
    floor : float or None, optional
        Height of a flat hard floor, or ``None`` (default) for none.
    fixed : array_like of bool, shape (N,), optional
        Grains held fixed (a simulation's hard base). Default: none fixed.
    max_overlap : float or None, optional
        Refuse pairs that overlap by more than this fraction of the smaller diameter
        (default 0.5), coincident grains among them: such rows are duplicates or corruption,
        and a contact normal of coincident centres is undefined. ``None`` accepts anything
        (then :func:`bridges.overlaps` reports it).
    origin : (float, float, float), optional
        Where the zero of ``centres`` (and ``floor``) lies in the frame they came from: a
        grain's position there is ``origin + centre`` (to float64's precision at the origin).
        Default (0, 0, 0). Readers and
        :func:`bridges.segment` set it when positions lie so far from zero that float64 would
        lose their digits (see :attr:`resolution`); the geometry uses ``centres`` alone.

    Raises
    ------
    ValueError
        On NaN or infinite coordinates or radii, non-positive radii, wrong shapes, length
        mismatches, a non-positive or non-finite box, a non-finite floor, a non-boolean
        ``fixed``, or two grains overlapping by more than ``max_overlap``. The message names
        the problem and the first offending grain or pair.

    Notes
    -----
    Shallow overlaps are allowed, since measured packings overlap by their coordinate error;
    see :func:`bridges.overlaps`. The arrays are copied and made read-only, so a Packing never
    changes
    after validation.

    Examples
    --------
    >>> import bridges as br
    >>> p = br.Packing([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]], 0.5, box=(4.0, 4.0), floor=0.0)
    >>> len(p), p.box
    (2, (4.0, 4.0))
    """

    def __init__(self, centres, radii, box=None, floor=None, fixed=None, *,
                 max_overlap: float | None = MAX_OVERLAP, origin=None):
        if max_overlap is not None:
            max_overlap = check.positive(max_overlap, "max_overlap")
        centres = _lengths(centres, "centres must be an (N, 3) array of real numbers")
        if centres.ndim == 1 and centres.size == 0:
            centres = centres.reshape(0, 3)
        if centres.ndim != 2 or centres.shape[1] != 3:
            raise ValueError(f"centres must have shape (N, 3), got {centres.shape}")
        n = len(centres)
        bad = ~np.isfinite(centres)
        if bad.any():
            raise ValueError(f"centres contain NaN or inf (first at grain {_first_bad(bad)})")
        origin = _lengths((0.0, 0.0, 0.0) if origin is None else origin,
                          "origin must be three real numbers (x, y, z)")
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            raise ValueError(f"origin must be three finite numbers (x, y, z), got {origin}")

        radii = _lengths(radii, "radii must be real numbers")
        if radii.ndim == 0:
            radii = np.full(n, float(radii))
        if radii.ndim != 1:
            raise ValueError(f"radii must have shape (N,), got {radii.shape}")
        if len(radii) != n:
            raise ValueError(f"radii has length {len(radii)} but centres has {n} grains")
        if (~np.isfinite(radii)).any():
            raise ValueError(
                f"radii contain NaN or inf (first at grain {_first_bad(~np.isfinite(radii))})"
            )
        if (radii <= 0).any():
            first = _first_bad(radii <= 0)
            raise ValueError(
                f"radii must be positive (grain {first} has radius {radii[first]})"
            )

        # before wrapping into the box, which hides how far from zero the centres were given
        if floor is not None:
            floor = check.real(floor, "floor")
        largest = max(float(np.abs(centres).max(initial=0.0)), abs(floor or 0.0))
        with np.errstate(over="ignore"):  # inf at the largest floats: nothing is resolved
            self._resolution = float(np.spacing(largest))

        if box is not None:
            box_array = _lengths(box, f"box must be (Lx, Ly) or None, got {box!r}")
            if box_array.shape != (2,):
                raise ValueError(f"box must be (Lx, Ly) or None, got shape {box_array.shape}")
            if not np.all(np.isfinite(box_array)) or np.any(box_array <= 0):
                raise ValueError(f"box lengths must be positive and finite, got {tuple(box)}")
            box = (float(box_array[0]), float(box_array[1]))
            for axis, length in enumerate(box):
                wrapped = np.mod(centres[:, axis], length)
                # np.mod of a tiny negative number rounds up to exactly `length`.
                wrapped[wrapped >= length] = 0.0
                centres[:, axis] = wrapped

        if fixed is None:
            fixed = np.zeros(n, dtype=bool)
        else:
            fixed_in = np.asarray(fixed)
            if fixed_in.shape != (n,):
                raise ValueError(f"fixed must have shape ({n},), got {fixed_in.shape}")
            if fixed_in.dtype != bool:
                if fixed_in.dtype.kind not in "iuf" or not np.isin(fixed_in, (0, 1)).all():
                    raise ValueError("fixed must be boolean (or 0/1)")
            fixed = fixed_in.astype(bool)

        if max_overlap is not None and floor is not None and (~fixed).any():
            # fixed grains are held where they are (a base may sit below a floor)
            below = np.where(fixed, -np.inf, (floor - (centres[:, 2] - radii)) / (2.0 * radii))
            if below.max() > max_overlap:
                first = int(np.argmax(below))
                raise ValueError(f"grain {first} reaches {below[first]:.3g} of its diameter "
                                 f"below the floor {floor:g}, more than "
                                 f"max_overlap={max_overlap:g}: is the floor where the grains "
                                 f"are?")
        if max_overlap is not None:
            pairs = deep_overlaps(centres, radii, box, max_overlap)
            if len(pairs):
                raise ValueError(_describe_overlap(centres, radii, box, pairs, max_overlap))

        for array in (centres, radii, fixed):
            check.readonly(array)
        self._centres, self._radii, self._fixed = centres, radii, fixed
        self._box, self._floor = box, floor
        self._origin = tuple(float(v) for v in origin)

    # ----------------------------------------------------------------- fields
    @property
    def centres(self) -> np.ndarray:
        """Sphere centres, (N, 3) float64, read-only; wrapped into the box when periodic."""
        return self._centres

    @property
    def radii(self) -> np.ndarray:
        """Sphere radii, (N,) float64, read-only."""
        return self._radii

    @property
    def box(self) -> tuple[float, float] | None:
        """Lateral periodic box ``(Lx, Ly)``, or ``None``."""
        return self._box

    @property
    def floor(self) -> float | None:
        """Floor height, or ``None``."""
        return self._floor

    @property
    def fixed(self) -> np.ndarray:
        """Fixed (base) grains, (N,) bool, read-only."""
        return self._fixed

    @property
    def origin(self) -> tuple[float, float, float]:
        """Where the zero of the centres lies in the frame they came from (see the class)."""
        return self._origin

    @property
    def resolution(self) -> float:
        """The step of float64 at the largest coordinate the packing was given (centres
        before wrapping into the box, floor): no position is known better than this."""
        return self._resolution

    def __len__(self) -> int:
        return len(self._radii)

    def __repr__(self) -> str:
        origin = f", origin={self._origin}" if any(self._origin) else ""
        return (
            f"Packing(n={len(self)}, box={self._box}, floor={self._floor}, "
            f"fixed={int(self._fixed.sum())}{origin})"
        )

    def __eq__(self, other) -> bool:
        if not isinstance(other, Packing):
            return NotImplemented
        return (
            self._box == other._box
            and self._floor == other._floor
            and self._origin == other._origin
            and np.array_equal(self._centres, other._centres)
            and np.array_equal(self._radii, other._radii)
            and np.array_equal(self._fixed, other._fixed)
        )

    __hash__ = None  # equal by value; hashing whole arrays would be costly and is never needed

    # ------------------------------------------------------- derived quantities
    def analysis_region(self, margin: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
        """Box ``(lo, hi)`` away from the boundaries, used for bulk averages.

        Vertically the region runs from ``margin`` mean diameters above the base (the floor,
        or the lowest grain bottom when there is none) to ``margin`` mean diameters below the
        free surface, taken as the top of the highest grain. Laterally it is the whole box
        when periodic, otherwise the grains' bounding box shrunk by ``margin`` diameters.

        Raises
        ------
        ValueError
            If the packing is empty or the margin leaves a region narrower than two mean
            diameters in some direction.
        """
        margin = check.real(margin, "margin")
        if margin < 0:
            raise ValueError(f"margin must be non-negative, got {margin}")
        if len(self) == 0:
            raise ValueError("an empty packing has no analysis region")
        diameter = 2.0 * float(self._radii.mean())
        width = margin * diameter
        bottoms = self._centres - self._radii[:, None]
        tops = self._centres + self._radii[:, None]
        lo = bottoms.min(axis=0) + width
        hi = tops.max(axis=0) - width
        if self._floor is not None:
            lo[2] = self._floor + width
        if self._box is not None:
            lo[:2] = -np.inf
            hi[:2] = np.inf
        # A region a grain or so across would give a "bulk" fraction of 0 or 1.
        if np.any(hi - lo < _MIN_REGION_DIAMETERS * diameter):
            raise ValueError(
                f"margin {margin} (in mean diameters) leaves no analysis region at least "
                f"{_MIN_REGION_DIAMETERS:g} diameters wide (it would span {_span(lo, hi)})"
            )
        return lo, hi

    def packing_fraction(self, margin: float = 3.0, region=None) -> float:
        """Solid volume fraction of a bulk region.

        Parameters
        ----------
        margin : float, optional
            Distance from base, free surface and (non-periodic) side walls, in mean grain
            diameters; see :meth:`analysis_region`. Default 3.
        region : (lo, hi) pair of 3-vectors, optional
            An explicit box instead; in a periodic packing its x and y bounds are ignored and
            the whole lateral box is used.

        Returns
        -------
        float
            Exact sphere volume inside the region (grains cut by its faces count only their
            inner part) divided by the region volume. Overlaps are counted twice.
        """
        if region is None:
            lo, hi = self.analysis_region(margin)
        else:
            lo, hi = (np.array(bound, dtype=float) for bound in region)
            if lo.shape != (3,) or hi.shape != (3,):
                raise ValueError("region must be two 3-vectors (lo, hi)")
            if self._box is not None:
                lo[:2], hi[:2] = -np.inf, np.inf
            if np.any(np.isnan(lo) | np.isnan(hi)) or np.any(hi <= lo):
                raise ValueError(f"region is empty: {_span(lo, hi)}")
        if self._box is None:
            if not np.all(np.isfinite(np.concatenate([lo, hi]))):
                raise ValueError("a non-periodic packing needs finite region bounds")
            area = (hi[0] - lo[0]) * (hi[1] - lo[1])
        else:
            area = self._box[0] * self._box[1]
        # In a periodic packing a grain cut by a side of the box is completed by its image,
        # so only the vertical bounds clip volumes.
        solid = sphere_box_volume(self._centres, self._radii, lo, hi).sum()
        return float(solid / (area * (hi[2] - lo[2])))

    # ----------------------------------------------------------------------- I/O
    def save(self, path: str | os.PathLike, extra: dict | None = None) -> None:
        """Write the packing to ``.npz`` (every field, lossless) or ``.csv``.

        The CSV holds columns ``x, y, z, r`` (and ``fixed`` when any grain is fixed) written
        with 17 significant digits, so float64 values survive a round trip; box, floor and a
        non-zero origin go in a ``# bridges:`` comment line. The write is atomic: on error
        no file is left.

        Parameters
        ----------
        path : str or path-like
        extra : dict of str to array_like, optional
            Further named arrays stored in an ``.npz`` beside the packing's own (for example
            a simulation's resumable state); :func:`load` ignores them. Not for ``.csv``.

        Raises
        ------
        ValueError
            If the suffix is neither ``.npz`` nor ``.csv``, or ``extra`` is given for a CSV,
            names one of the packing's own arrays, or holds an object array.
        """
        _packing_io.write(path, self._centres, self._radii, self._box, self._floor,
                          self._fixed, extra, self._origin)


def _pair_distance(centres, box, i: int, j: int) -> float:
    delta = centres[i] - centres[j]
    if box is not None:
        delta[:2] -= np.asarray(box) * np.round(delta[:2] / np.asarray(box))
    return float(np.sqrt(delta @ delta))


def deep_overlaps(centres: np.ndarray, radii: np.ndarray, box, max_overlap: float) -> np.ndarray:
    """Pairs ``i < j`` overlapping by more than ``max_overlap`` of the smaller diameter.

    Each grain is checked against its few nearest centres (a k-d tree query, linear in N
    whatever the number of duplicated rows), which finds every such pair of a packing where
    no grain overlaps that deeply with more than a handful of others.

    Returns
    -------
    ndarray of int64, shape (K, 2), sorted.
    """
    n = len(radii)
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    boxsize = None
    if box is not None:
        if min(box) <= 2.0 * 2.0 * float(radii.max()):
            # Too narrow for the periodic tree; such a box is refused by the contact search.
            boxsize = None
        else:
            boxsize = [box[0], box[1], 0.0]
    # No pair farther apart than this overlaps by more than max_overlap of the smaller
    # diameter (r_i + r_j - 2 m min(r_i, r_j) at its largest): neighbours beyond it need not
    # be searched, which makes the query several times faster on a packing without such
    # overlaps, and finds the same pairs (the nearest ones within the bound).
    r_max, r_min = float(radii.max()), float(radii.min())
    bound = r_max + (1.0 - 2.0 * max_overlap) * (r_max if max_overlap <= 0.5 else r_min)
    if bound <= 0.0:
        return np.empty((0, 2), dtype=np.int64)
    tree = cKDTree(centres, boxsize=boxsize)
    k = min(_OVERLAP_NEIGHBOURS + 1, n)
    distance, index = tree.query(centres, k=k, distance_upper_bound=bound * (1.0 + 1e-9))
    # index == n pads a short neighbour list (none left within the bound)
    rows, cols = np.nonzero(index[:, 1:] < n)
    i, j, d = rows, index[:, 1:][rows, cols], distance[:, 1:][rows, cols]
    # j == i happens among identical points, where the query may list the point itself
    # after a duplicate of it
    valid = j != i
    i, j, d = i[valid], j[valid], d[valid]
    depth = radii[i] + radii[j] - d
    deep = depth > max_overlap * 2.0 * np.minimum(radii[i], radii[j])
    pairs = np.unique(np.sort(np.column_stack([i[deep], j[deep]]), axis=1), axis=0)
    return pairs.astype(np.int64).reshape(-1, 2)


def _describe_overlap(centres, radii, box, pairs, max_overlap) -> str:
    i, j = (int(v) for v in pairs[0])
    distance = _pair_distance(centres, box, i, j)
    what = ("coincide" if distance == 0.0 else
            f"overlap by {(radii[i] + radii[j] - distance) / (2 * min(radii[i], radii[j])):.3g} "
            f"of the smaller diameter")
    more = f" ({len(pairs)} such pairs)" if len(pairs) > 1 else ""
    return (f"grains {i} and {j} {what}, more than max_overlap={max_overlap:g}{more}: "
            f"duplicated or corrupt rows? (bridges.load(..., deep_overlaps='drop') keeps one "
            f"grain of each such pair)")


def check_packing(packing) -> Packing:
    """``packing`` itself if it is a :class:`Packing`, TypeError otherwise."""
    if not isinstance(packing, Packing):
        raise TypeError(f"expected a bridges.Packing, got {type(packing).__name__}")
    return packing


def load(path: str | os.PathLike, *, deep_overlaps: str = "refuse", **options):
    """Read a packing from ``.npz``, ``.csv`` or a LAMMPS / LIGGGHTS dump.

    Parameters
    ----------
    path : str or path-like
        An ``.npz`` written by :meth:`Packing.save` (keys ``centres``, ``radii`` and optional
        ``box``, ``floor``, ``fixed``; never unpickled), or a ``.csv``. A CSV may start with
        ``#`` comment lines; a ``# bridges: box=Lx,Ly floor=z origin=x,y,z`` line sets box,
        floor and origin (each optional). A coordinate column so far from zero that float64
        would keep fewer than 9 significant digits of the packing's extent, and would round
        digits its text writes, is read from that text relative to its smallest value (to a
        multiple of the box length if periodic), exactly, and that offset becomes the
        Packing's ``origin``. Its
        first other line is either a header naming ``x, y, z`` and one of ``r``/``radius``
        or ``d``/``diameter`` (several must agree; plus an optional ``fixed``; other columns
        are ignored), or already data, then read as ``x, y, z, r``. Commas or whitespace
        separate fields. An ``.npz`` is checked before it is inflated (its members' declared
        sizes, at most 1 GiB in all, and their array headers; no name twice).
        Or a LAMMPS or LIGGGHTS text dump (``.dump``, ``.lammpstrj``, either gzipped as
        ``.gz``, or any file whose first line is ``ITEM: TIMESTEP``), read by
        :func:`read_lammps_dump`.
    deep_overlaps : {"refuse", "drop", "allow"}
        Grains overlapping by more than :data:`MAX_OVERLAP` of a diameter (duplicated rows):
        refuse the file (default), drop the later grain of each such pair with a warning
        that counts them, or keep them all (``Packing(..., max_overlap=None)``).
    **options
        ``frame``, ``radius`` and ``floor`` of :func:`read_lammps_dump`, for dumps only.

    Returns
    -------
    Packing
        Or, for a dump read with ``frame="all"``, a list of Packings, one per frame.

    Raises
    ------
    ValueError
        For an unknown suffix, missing fields or columns, unparsable numbers, size columns
        that disagree, a damaged or oversized archive, or any value :class:`Packing`
        rejects; the message names the file.
    TypeError
        For ``options`` with a file that is not a dump, or an option the dump reader does
        not take.
    FileNotFoundError
        If the file does not exist.

    Examples
    --------
    Finney's measured ball-bearing packing ships with the package, as a CSV of diameters:

    >>> import bridges as br
    >>> p = br.load(br.paths.DATA / "finney176.csv")
    >>> p.box is None, p.floor is None, len(p)
    (True, True, 176)
    >>> p == br.datasets.finney()
    True
    """
    check.choice(deep_overlaps, DEEP_OVERLAPS, "deep_overlaps")
    if _lammps.is_dump(path):
        return read_lammps_dump(path, deep_overlaps=deep_overlaps, **options)
    if options:
        given = ", ".join(f"{name}=" for name in options)
        raise TypeError(f"{given} {'applies' if len(options) == 1 else 'apply'} to LAMMPS "
                        f"dumps only, and {path} is not one (.dump, .lammpstrj, optionally "
                        f".gz, or a first line ITEM: TIMESTEP)")
    return _validated(path, _packing_io.read(path), deep_overlaps)


def _validated(path, fields: dict, deep_overlaps: str, where: str | None = None) -> Packing:
    """The Packing of a file's fields, its errors prefixed by the file (and ``where`` in
    it: a dump's frame)."""
    source = str(path) if where is None else f"{path}: {where}"
    try:
        if deep_overlaps == "drop":
            fields = _drop_deep_overlaps(source, Packing(**fields, max_overlap=None))
        return Packing(**fields, **({"max_overlap": None} if deep_overlaps == "allow" else {}))
    except (TypeError, ValueError) as error:
        raise ValueError(f"{source}: {error}") from None


def read_lammps_dump(path: str | os.PathLike, *, frame=-1, radius=None, floor="auto",
                     deep_overlaps: str = "refuse"):
    """Read a LAMMPS or LIGGGHTS text dump (``dump atom``, ``dump custom``) as packings.

    Lengths stay in the file's unit (its LAMMPS ``units`` style); nothing is rescaled.

    Parameters
    ----------
    path : str or path-like
        A text dump, optionally gzipped (recognised by its magic bytes). Each frame is a
        header (``ITEM: TIMESTEP``, ``ITEM: NUMBER OF ATOMS``, ``ITEM: BOX BOUNDS``) and
        ``ITEM: ATOMS`` with its columns, in any order and with any others beside them:
        ``id``, ``type``, the coordinates ``x y z`` (or unwrapped ``xu yu zu``, scaled
        ``xs ys zs``, scaled unwrapped ``xsu ysu zsu``; the first complete set in this order
        is used) and ``radius`` or ``diameter``. A column named twice (``type type`` in many
        LIGGGHTS decks) is read from its first occurrence.
    frame : int or "all", optional
        The frame to read: an index from 0, negative from the end; default -1, the last.
        ``"all"``: every frame, as a list of packings.
    radius : float or mapping of int to float, optional
        Radius of every grain, or of each atom type (``{1: 0.5, 2: 0.75}``, with a ``type``
        column), in the file's length unit; wins over the file's ``radius`` or ``diameter``
        column, and is required without one (``dump atom`` has none).
    floor : "auto", float or None, optional
        Height of the floor. ``"auto"`` (default): the box's lower z bound when z is not
        periodic and that bound is fixed (``f``) or shrink-wrapped with a minimum (``m``), as
        under a ``fix wall/gran ... zplane`` at ``zlo``; else none. A bound shrink-wrapped
        without a minimum (``s``) follows the lowest atom, not a wall: no floor then, with a
        warning. A number sets the floor there (in the file's coordinates), ``None`` sets
        none.
    deep_overlaps : {"refuse", "drop", "allow"}
        As for :func:`load`.

    Returns
    -------
    Packing or list of Packing
        One Packing, or one per frame for ``frame="all"``. Grains are in increasing ``id``
        (in file order without an ``id`` column): grain ``i`` of the Packing, and of its
        bridges, is the atom of the ``i``-th smallest id. None is fixed.

    Raises
    ------
    ValueError
        With one line naming the file, the frame and the problem: a truncated frame, rows
        that disagree with ``NUMBER OF ATOMS`` or with the columns, no coordinate columns,
        no radius column and no ``radius=``, a value that is no number, a repeated id, a
        triclinic box with non-zero tilt, a frame the file does not have, or any value that
        :class:`Packing` rejects.
    TypeError
        For a ``frame`` that is neither an integer nor ``"all"``.
    FileNotFoundError
        If the file does not exist.

    Notes
    -----
    The box comes from ``ITEM: BOX BOUNDS``. When x and y are both periodic (``pp``) the
    Packing's box is ``(xhi - xlo, yhi - ylo)`` and x, y are shifted by ``(xlo, ylo)``, so
    that they lie in ``[0, Lx) x [0, Ly)`` (unwrapped coordinates are wrapped); z is never
    shifted, so the floor and heights keep the file's values. Any other lateral boundary
    gives ``box=None`` and coordinates as in the file: a Packing is periodic in x and y or in
    neither, so a dump periodic in one of them only is read as not periodic, with a warning
    (contacts across the periodic faces are lost). A periodic z is wrapped into
    ``[zlo, zhi)``, not periodic in the Packing. A triclinic box (``xy xz yz`` in the
    header) is refused unless every tilt factor is zero. A dump of an old LAMMPS version,
    which names no boundary flags, is read as fixed on every side.

    The file is read once, frame by frame, converting only the frame asked for and only the
    columns needed, in whole blocks (:func:`numpy.loadtxt`): a dump of 10⁶ atoms reads in
    about two seconds (``benchmarks/bench_lammps.py``), memory grows with one frame, not
    with the file.

    Examples
    --------
    Two grains that touch across the periodic x faces of a box whose origin is (-2, -2, 0):

    >>> import tempfile
    >>> from pathlib import Path
    >>> import bridges as br
    >>> folder = tempfile.TemporaryDirectory()
    >>> dump = Path(folder.name) / "two.dump"
    >>> _ = dump.write_text(
    ...     "ITEM: TIMESTEP\\n1000\\nITEM: NUMBER OF ATOMS\\n2\\n"
    ...     "ITEM: BOX BOUNDS pp pp fm\\n-2 2\\n-2 2\\n0 10\\n"
    ...     "ITEM: ATOMS id type x y z radius\\n"
    ...     "2 1 1.5 0 0.5 0.5\\n"
    ...     "1 1 -1.5 0 0.5 0.5\\n")
    >>> p = br.read_lammps_dump(dump)
    >>> p.box, p.floor, p.centres.tolist()
    ((4.0, 4.0), 0.0, [[0.5, 2.0, 0.5], [3.5, 2.0, 0.5]])
    >>> len(br.contacts(p, tol=1e-9))
    1
    >>> len(br.load(dump, frame="all"))
    1
    >>> folder.cleanup()
    """
    check.choice(deep_overlaps, DEEP_OVERLAPS, "deep_overlaps")
    packings = [packing for packing, _ in _dump_frames(path, frame=frame, radius=radius,
                                                       floor=floor,
                                                       deep_overlaps=deep_overlaps)]
    return packings if frame == _lammps.FRAME_ALL else packings[0]


def _dump_frames(path, *, frame=-1, radius=None, floor="auto",
                 deep_overlaps: str = "refuse") -> list[tuple[Packing, _lammps.Frame]]:
    """The chosen frames of a dump, each as a Packing and the frame it comes from."""
    frames = _lammps.read(path, frame=frame, radius=radius, floor=floor)
    return [(_validated(path, f.fields, deep_overlaps, f.describe()), f)
            for f in frames]


def _drop_deep_overlaps(path, packing: Packing) -> dict:
    """The fields of ``packing`` without the later grain of each too deep overlap."""
    keep = np.ones(len(packing), dtype=bool)
    while True:
        kept = np.flatnonzero(keep)
        pairs = deep_overlaps(packing.centres[kept], packing.radii[kept], packing.box,
                              MAX_OVERLAP)
        if not len(pairs):
            break
        # the later of each pair goes; its earlier partner stays unless it is itself later
        # in another pair, which the next pass sees
        keep[kept[np.unique(pairs[:, 1])]] = False
    dropped = len(packing) - int(keep.sum())
    if dropped:
        warnings.warn(f"{path}: dropped {dropped} grains overlapping others by more than "
                      f"{MAX_OVERLAP:g} of a diameter (duplicated rows)", stacklevel=3)
    return {"centres": packing.centres[keep], "radii": packing.radii[keep],
            "box": packing.box, "floor": packing.floor, "fixed": packing.fixed[keep],
            "origin": packing.origin}
