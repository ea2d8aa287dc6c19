"""The Packing model: sphere centres and radii, lateral periodicity, floor, fixed base grains.

A :class:`Packing` is the plain-data hand-off between every stage of the pipeline
(simulation, segmentation, user files -> contacts -> supports -> bridges). It is validated
once, on construction, so that later stages can trust its arrays.
"""

from __future__ import annotations

import os

import numpy as np

from bridges import _packing_io
from bridges import _validate as check
from bridges._geometry import sphere_box_volume

__all__ = ["Packing", "check_packing", "load"]

_MIN_REGION_DIAMETERS = 2.0


def _span(lo: np.ndarray, hi: np.ndarray) -> str:
    return " x ".join(f"[{a:.4g}, {b:.4g}]" for a, b in zip(lo, hi, strict=True))


def _first_bad(mask: np.ndarray) -> int:
    """Index of the first grain flagged in a (N,) or (N, k) boolean mask."""
    rows = np.flatnonzero(mask.reshape(len(mask), -1).any(axis=1))
    return int(rows[0])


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

    Raises
    ------
    ValueError
        On NaN or infinite coordinates or radii, non-positive radii, wrong shapes, length
        mismatches, a non-positive or non-finite box, a non-finite floor, or a non-boolean
        ``fixed``. The message names the problem and the first offending grain.

    Notes
    -----
    Overlaps are allowed, since measured packings overlap by their coordinate error; see
    :meth:`overlaps`. The arrays are copied and made read-only, so a Packing never changes
    after validation.

    Examples
    --------
    >>> import bridges as br
    >>> p = br.Packing([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]], 0.5, box=(4.0, 4.0), floor=0.0)
    >>> len(p), p.box
    (2, (4.0, 4.0))
    """

    def __init__(self, centres, radii, box=None, floor=None, fixed=None):
        try:
            centres = np.array(centres, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ValueError(f"centres must be an (N, 3) array of real numbers: {error}") from None
        if centres.ndim == 1 and centres.size == 0:
            centres = centres.reshape(0, 3)
        if centres.ndim != 2 or centres.shape[1] != 3:
            raise ValueError(f"centres must have shape (N, 3), got {centres.shape}")
        n = len(centres)
        bad = ~np.isfinite(centres)
        if bad.any():
            raise ValueError(f"centres contain NaN or inf (first at grain {_first_bad(bad)})")

        try:
            radii = np.array(radii, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ValueError(f"radii must be real numbers: {error}") from None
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

        if box is not None:
            try:
                box_array = np.array(box, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"box must be (Lx, Ly) or None, got {box!r}") from None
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

        if floor is not None:
            floor = check.real(floor, "floor")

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

        for array in (centres, radii, fixed):
            check.readonly(array)
        self._centres, self._radii, self._fixed = centres, radii, fixed
        self._box, self._floor = box, floor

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

    def __len__(self) -> int:
        return len(self._radii)

    def __repr__(self) -> str:
        return (
            f"Packing(n={len(self)}, box={self._box}, floor={self._floor}, "
            f"fixed={int(self._fixed.sum())})"
        )

    def __eq__(self, other) -> bool:
        if not isinstance(other, Packing):
            return NotImplemented
        return (
            self._box == other._box
            and self._floor == other._floor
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
        with 17 significant digits, so float64 values survive a round trip; box and floor go
        in a ``# bridges:`` comment line. The write is atomic: on error no file is left.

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
                          self._fixed, extra)


def check_packing(packing) -> Packing:
    """``packing`` itself if it is a :class:`Packing`, TypeError otherwise."""
    if not isinstance(packing, Packing):
        raise TypeError(f"expected a bridges.Packing, got {type(packing).__name__}")
    return packing


def load(path: str | os.PathLike) -> Packing:
    """Read a packing from ``.npz`` or ``.csv``.

    Parameters
    ----------
    path : str or path-like
        An ``.npz`` written by :meth:`Packing.save` (keys ``centres``, ``radii`` and optional
        ``box``, ``floor``, ``fixed``; never unpickled), or a ``.csv``. A CSV may start with
        ``#`` comment lines; a ``# bridges: box=Lx,Ly floor=z`` line sets box and floor. Its
        first other line is either a header naming ``x, y, z`` and one of ``r``/``radius``
        or ``d``/``diameter`` (plus an optional ``fixed``; other columns are ignored), or
        already data, then read as ``x, y, z, r``. Commas or whitespace separate fields.

    Returns
    -------
    Packing

    Raises
    ------
    ValueError
        For an unknown suffix, missing fields or columns, unparsable numbers, or any value
        :class:`Packing` rejects; the message names the file.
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
    fields = _packing_io.read(path)
    try:
        return Packing(**fields)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{path}: {error}") from None
