"""Currents from ocean-model files: CF-convention NetCDF to a scenario ``grid`` field.

HYCOM, Copernicus Marine (CMEMS) and NOAA's operational forecasts publish
gridded currents in NetCDF with the CF conventions: eastward and northward
velocity (``uo``/``vo``, ``u``/``v`` or ``water_u``/``water_v``, found by their
``standard_name``), on ``longitude``/``latitude`` or projected ``x``/``y``
axes, a ``time`` axis, often a ``depth`` axis, land masked as NaN (a
``_FillValue``). :func:`from_xarray` turns such a dataset into the
scenario's ``grid`` field in its local metric frame (x east, y north, metres
about an origin), with frames in time as MODEL.md specifies them;
:func:`from_netcdf` does the same from a file. :class:`LocalFrame` gives
start, goal and obstacles in longitude/latitude.

The one idea: a planner works in a flat metric frame over a few kilometres,
so longitudes and latitudes are projected once, about one origin, with an
azimuthal equidistant projection (pyproj), and the current is resampled onto
a regular grid in that frame. Over a grid reaching a distance ``d`` from the
origin, the projection's scale differs from 1 by at most ``(d / R)^2 / 6``
(``R`` = 6371 km): 4e-7 at 10 km, 4e-5 at 100 km (``LocalFrame.max_distortion``
computes it from PROJ's own scale factors; tests check both). The velocity's
east/north components are turned into the frame's axes at each point (the
meridians converge: at 10 km east of the origin at 52 N grid north is 0.07
degrees off true north).

Needs the ``data`` extra (``pip install boatsqp[data]``): xarray, pyproj and
netCDF4. Of the two NetCDF engines xarray offers, netCDF4 (Unidata's
library) is the one chosen: it reads both the NetCDF-4/HDF5 files that CMEMS
serves and the NetCDF-3 classic files that THREDDS servers (HYCOM's among
them) often return, and it writes the files the tests and
``scripts/make_estuary_sample.py`` make; h5netcdf reads NetCDF-4 only.
"""

from __future__ import annotations

import datetime as _dt
import math
import numbers
from dataclasses import dataclass
from dataclasses import field as _field
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Obstacle = Dict[str, Any]

#: Earth's mean radius, m (IUGG), for the distortion bound of the docstring.
EARTH_RADIUS = 6_371_000.0

# CF standard names of the velocity components, then the usual variable names
_EAST_NAMES = ("eastward_sea_water_velocity", "surface_eastward_sea_water_velocity",
               "eastward_water_velocity", "baroclinic_eastward_sea_water_velocity")
_NORTH_NAMES = ("northward_sea_water_velocity", "surface_northward_sea_water_velocity",
                "northward_water_velocity", "baroclinic_northward_sea_water_velocity")
_U_VARS = ("uo", "u", "water_u", "ucur", "u_velocity")
_V_VARS = ("vo", "v", "water_v", "vcur", "v_velocity")


def _import_data_deps() -> Tuple[Any, Any]:
    try:
        import pyproj
        import xarray
    except ImportError as e:  # pragma: no cover - the tests install the extra
        raise ImportError(
            f"boatsqp.currents needs xarray, pyproj and netCDF4 ({e}): pip install 'boatsqp[data]'"
        ) from e
    return xarray, pyproj


class CurrentDataError(ValueError):
    """A dataset that cannot be turned into a current field; the message names
    the variable, coordinate or argument and the value."""


# ---------------------------------------------------------------- the local frame


class LocalFrame:
    """East/north metres about ``origin`` = (longitude, latitude), degrees.

    An azimuthal equidistant projection on the WGS84 ellipsoid (pyproj):
    distances and directions from the origin are exact, and the scale
    elsewhere differs from 1 by at most ``(d / R)^2 / 6`` at distance ``d``.
    """

    def __init__(self, origin: Tuple[float, float]):
        _, pyproj = _import_data_deps()
        lon0, lat0 = (float(origin[0]), float(origin[1]))
        if not (math.isfinite(lon0) and -180.0 <= lon0 <= 360.0):
            raise CurrentDataError(f"origin longitude = {lon0}: must be finite degrees east")
        if not (math.isfinite(lat0) and -89.0 <= lat0 <= 89.0):
            raise CurrentDataError(f"origin latitude = {lat0}: must be within [-89, 89] degrees")
        self.origin = (lon0, lat0)
        self.crs = pyproj.CRS.from_proj4(
            f"+proj=aeqd +lat_0={lat0!r} +lon_0={lon0!r} +datum=WGS84 +units=m +no_defs")
        self._proj = pyproj.Proj(self.crs)
        self._fwd = pyproj.Transformer.from_crs("EPSG:4326", self.crs, always_xy=True)
        self._inv = pyproj.Transformer.from_crs(self.crs, "EPSG:4326", always_xy=True)

    def __repr__(self) -> str:
        return f"LocalFrame(origin=({self.origin[0]!r}, {self.origin[1]!r}))"

    def _wrap(self, lon: Any) -> Array:
        # longitudes as the source writes them (0..360 for HYCOM) near the origin's
        lon = np.asarray(lon, dtype=float)
        out: Array = (lon - self.origin[0] + 180.0) % 360.0 - 180.0 + self.origin[0]
        return out

    def xy(self, lon: Any, lat: Any) -> Tuple[Array, Array]:
        """Metres east and north of the origin of longitudes and latitudes (arrays broadcast)."""
        x, y = self._fwd.transform(self._wrap(lon), np.asarray(lat, dtype=float))
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)

    def lonlat(self, x: Any, y: Any) -> Tuple[Array, Array]:
        """Longitudes and latitudes of points ``x`` east, ``y`` north of the origin (m)."""
        lon, lat = self._inv.transform(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        return np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)

    def axes_at(self, lon: Any, lat: Any) -> Tuple[Array, Array]:
        """Unit vectors of true east and true north in the frame's (x, y) at
        each point, shape ``(..., 2)`` each: what turns a current's east/north
        components into the frame's."""
        lon = self._wrap(lon)
        lat = np.asarray(lat, dtype=float)
        d = 1e-5  # degrees, ~1 m
        x0, y0 = self.xy(lon, lat)
        xe, ye = self.xy(lon + d, lat)
        xn, yn = self.xy(lon, lat + d)
        east = np.stack([xe - x0, ye - y0], axis=-1)
        north = np.stack([xn - x0, yn - y0], axis=-1)
        east /= np.linalg.norm(east, axis=-1, keepdims=True)
        north /= np.linalg.norm(north, axis=-1, keepdims=True)
        return east, north

    def max_distortion(self, lon: Any, lat: Any) -> float:
        """Largest ``|scale - 1|`` of the projection over the points, from
        PROJ's meridional and parallel scale factors."""
        f = self._proj.get_factors(self._wrap(lon).ravel(), np.asarray(lat, dtype=float).ravel())
        h = np.abs(np.asarray(f.meridional_scale) - 1.0)
        k = np.abs(np.asarray(f.parallel_scale) - 1.0)
        return float(max(h.max(initial=0.0), k.max(initial=0.0)))

    # helpers for scenarios given in longitude/latitude

    def point(self, lon: float, lat: float) -> List[float]:
        """``[x, y]`` of one point."""
        x, y = self.xy(lon, lat)
        return [float(x), float(y)]

    def state(self, lon: float, lat: float, heading: float = 0.0,
              velocity: Tuple[float, float] = (0.0, 0.0), omega: float = 0.0) -> List[float]:
        """A start state at (lon, lat): heading in radians from true north toward
        east (turned into the frame's, which is grid north), velocity east/north, m/s."""
        x, y = self.point(lon, lat)
        east, north = self.axes_at(lon, lat)
        v = velocity[0] * east + velocity[1] * north
        grid_north = math.atan2(float(north[0]), float(north[1]))
        return [x, y, float(heading) + grid_north, float(v[0]), float(v[1]), float(omega)]

    def goal(self, lon: float, lat: float, heading: Optional[float] = None,
             stop: bool = True) -> List[Optional[float]]:
        """A goal at (lon, lat): heading as in :meth:`state` or free (None);
        ``stop`` asks for zero velocity and turn rate, else they are free."""
        x, y = self.point(lon, lat)
        h: Optional[float] = None
        if heading is not None:
            _, north = self.axes_at(lon, lat)
            h = float(heading) + math.atan2(float(north[0]), float(north[1]))
        rest: List[Optional[float]] = [0.0, 0.0, 0.0] if stop else [None, None, None]
        return [x, y, h] + rest

    def circle(self, lon: float, lat: float, radius: float) -> Obstacle:
        """A circle obstacle of ``radius`` metres about (lon, lat)."""
        if not (math.isfinite(radius) and radius > 0):
            raise CurrentDataError(f"radius = {radius}: must be finite and > 0 (m)")
        return {"shape": "circle", "center": self.point(lon, lat), "radius": float(radius)}

    def polygon(self, points: Sequence[Tuple[float, float]]) -> Obstacle:
        """A convex polygon obstacle with vertices given as (lon, lat) pairs."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
            raise CurrentDataError(f"points: {pts.shape} is not three or more (lon, lat) pairs")
        x, y = self.xy(pts[:, 0], pts[:, 1])
        return {"shape": "polygon", "points": [[float(a), float(b)] for a, b in zip(x, y)]}


# ---------------------------------------------------------------- reading datasets


@dataclass
class GriddedCurrent:
    """What :func:`from_xarray` returns.

    ``field`` is the scenario's ``current`` (a ``grid`` dict, with frames in
    time when the data has more than one time); ``obstacles`` the land as
    polygon obstacles (with ``land="obstacles"``, else empty); ``land`` the
    land mask on the grid's samples, ``[j][i]``; ``frame`` the local frame;
    ``times`` the frame times, seconds after departure; ``departure`` the
    data time of ``t = 0``.
    """

    field: Dict[str, Any]
    frame: LocalFrame
    land: NDArray[np.bool_]
    times: Array
    departure: np.datetime64
    obstacles: List[Obstacle] = _field(default_factory=list)

    def x(self) -> Array:
        """Sample x coordinates, m."""
        g = self.field
        out: Array = g["origin"][0] + g["spacing"][0] * np.arange(g["shape"][0], dtype=float)
        return out

    def y(self) -> Array:
        """Sample y coordinates, m."""
        g = self.field
        out: Array = g["origin"][1] + g["spacing"][1] * np.arange(g["shape"][1], dtype=float)
        return out


def _find(ds: Any, given: Optional[str], standard: Sequence[str], names: Sequence[str], what: str) -> str:
    if given is not None:
        if given not in ds.variables:
            raise CurrentDataError(f"{what} = {given!r}: no such variable (the dataset has {sorted(map(str, ds.data_vars))})")
        return given
    for v in ds.data_vars:
        if ds[v].attrs.get("standard_name") in standard:
            return str(v)
    for n in names:
        if n in ds.data_vars:
            return n
    raise CurrentDataError(
        f"{what}: no variable with standard_name {standard[0]!r} or named one of {list(names)}; "
        f"the dataset has {sorted(map(str, ds.data_vars))} (name it with {what}=...)")


def _axis(da: Any, kind: str) -> Optional[str]:
    """The dimension of ``da`` that is the ``kind`` axis (lon, lat, x, y, time, depth)."""
    units = {"lon": ("degrees_east", "degree_east", "degrees_E", "degreesE"),
             "lat": ("degrees_north", "degree_north", "degrees_N", "degreesN")}
    standard = {"lon": ("longitude",), "lat": ("latitude",), "x": ("projection_x_coordinate",),
                "y": ("projection_y_coordinate",), "time": ("time",), "depth": ("depth",)}
    names = {"lon": ("longitude", "lon", "nav_lon"), "lat": ("latitude", "lat", "nav_lat"),
             "x": ("x", "X", "easting"), "y": ("y", "Y", "northing"), "time": ("time", "t", "MT"),
             "depth": ("depth", "lev", "z", "deptht", "elevation")}
    for d in da.dims:
        c = da[d] if d in da.coords else None
        attrs = c.attrs if c is not None else {}
        if attrs.get("standard_name") in standard[kind] or attrs.get("units") in units.get(kind, ()):
            return str(d)
        if kind == "time" and c is not None and np.issubdtype(c.dtype, np.datetime64):
            return str(d)
        axis = attrs.get("axis")
        if kind == "depth" and axis == "Z":
            return str(d)
    for d in da.dims:
        if d in names[kind]:
            return str(d)
    return None


def _as_datetime64(t: Any, what: str) -> np.datetime64:
    try:
        if isinstance(t, _dt.datetime) and t.tzinfo is not None:
            t = t.astimezone(_dt.timezone.utc).replace(tzinfo=None)
        out: np.datetime64 = np.datetime64(t, "ns")
    except (ValueError, TypeError) as e:
        raise CurrentDataError(f"{what} = {t!r}: not a date and time ({e})") from e
    if np.isnat(out):
        raise CurrentDataError(f"{what} = {t!r}: not a date and time")
    return out


def _times(da: Any, tdim: Optional[str]) -> NDArray[Any]:
    if tdim is None:
        return np.array([], dtype="datetime64[ns]")
    vals = da[tdim].values
    if np.issubdtype(vals.dtype, np.datetime64):
        stamps: NDArray[Any] = vals.astype("datetime64[ns]")
        return stamps
    # cftime objects (a non-standard calendar) or undecoded numbers
    try:
        return np.array([np.datetime64(v.isoformat(), "ns") for v in vals])
    except AttributeError as e:
        raise CurrentDataError(
            f"{tdim}: values {vals[:3]!r}... are not decoded times (units {da[tdim].attrs.get('units')!r})") from e


def _bilinear(src_x: Array, src_y: Array, data: Array, qx: Array, qy: Array) -> Array:
    """Bilinear interpolation of ``data[..., j, i]`` on the rectilinear axes
    ``src_y[j]``, ``src_x[i]`` (increasing) at the points ``(qx, qy)``; held
    at the edges."""
    def locate(axis: Array, q: Array) -> Tuple[NDArray[np.intp], Array]:
        i = np.clip(np.searchsorted(axis, q) - 1, 0, len(axis) - 2)
        f = np.clip((q - axis[i]) / (axis[i + 1] - axis[i]), 0.0, 1.0)
        return i, f
    i, fx = locate(src_x, qx)
    j, fy = locate(src_y, qy)
    d00 = data[..., j, i]
    d01 = data[..., j, i + 1]
    d10 = data[..., j + 1, i]
    d11 = data[..., j + 1, i + 1]
    out: Array = (d00 * (1 - fx) * (1 - fy) + d01 * fx * (1 - fy) + d10 * (1 - fx) * fy + d11 * fx * fy)
    return out


def _water_bilinear(src_x: Array, src_y: Array, data: Array, land: NDArray[np.bool_], qx: Array,
                    qy: Array) -> Array:
    """Bilinear interpolation over the water samples only (normalized: the
    weights of land corners are dropped and the rest rescaled), so that the
    coast does not pull the current toward zero; 0 where every corner is land."""
    water = (~land).astype(float)
    num = _bilinear(src_x, src_y, np.where(land, 0.0, data), qx, qy)
    den = _bilinear(src_x, src_y, water, qx, qy)
    out: Array = np.where(den > 1e-12, num / np.where(den > 1e-12, den, 1.0), 0.0)
    return out


def _increasing(axis: Array, data: Array, dim: int, name: str) -> Tuple[Array, Array]:
    if len(axis) < 2:
        raise CurrentDataError(f"{name}: {len(axis)} value(s); a grid needs >= 2 along each axis")
    if np.all(np.diff(axis) < 0):
        return axis[::-1], np.flip(data, axis=dim)
    if not np.all(np.diff(axis) > 0):
        raise CurrentDataError(f"{name}: values are not strictly monotonic ({axis[:4]}...)")
    return axis, data


def _regular(axis: Array, rtol: float = 1e-6) -> bool:
    d = np.diff(axis)
    return bool(len(d) > 0 and np.all(np.abs(d - d.mean()) <= rtol * abs(d.mean())))


def _land_rectangles(land: NDArray[np.bool_], x: Array, y: Array, dx: float, dy: float) -> List[Obstacle]:
    """Land samples as axis-aligned polygon obstacles, each sample the cell of
    ``dx`` by ``dy`` about it: runs along each row, merged with the identical
    runs of the rows above."""
    ny, nx = land.shape
    open_runs: Dict[Tuple[int, int], int] = {}
    rects: List[Tuple[int, int, int, int]] = []  # i0, i1 (exclusive), j0, j1 (exclusive)
    for j in range(ny + 1):
        runs = set()
        if j < ny:
            i = 0
            while i < nx:
                if land[j, i]:
                    i0 = i
                    while i < nx and land[j, i]:
                        i += 1
                    runs.add((i0, i))
                else:
                    i += 1
        for run in list(open_runs):
            if run not in runs:
                rects.append((run[0], run[1], open_runs.pop(run), j))
        for run in runs:
            open_runs.setdefault(run, j)
    out = []
    for i0, i1, j0, j1 in sorted(rects, key=lambda r: (r[2], r[0])):
        xa, xb = x[i0] - dx / 2, x[i1 - 1] + dx / 2
        ya, yb = y[j0] - dy / 2, y[j1 - 1] + dy / 2
        out.append({"shape": "polygon",
                    "points": [[float(xa), float(ya)], [float(xb), float(ya)],
                               [float(xb), float(yb)], [float(xa), float(yb)]]})
    return out


# Most samples of one frame of a resampled grid: 4e6 (two 32 MB arrays a
# frame); a spacing of a millimetre over kilometres asked for 92 TiB.
MAX_GRID_SAMPLES = 4_000_000


def _check_grid(width: float, height: float, spacing: float) -> None:
    """A regular grid of ``spacing`` over ``width`` x ``height`` metres has
    at least two samples per axis and at most MAX_GRID_SAMPLES."""
    nx = math.floor(width / spacing + 1e-9) + 1
    ny = math.floor(height / spacing + 1e-9) + 1
    if nx < 2 or ny < 2 or nx * ny > MAX_GRID_SAMPLES:
        raise CurrentDataError(
            f"spacing = {spacing:g}: a grid of {nx} x {ny} samples over the source's {width:g} m x {height:g} m "
            f"(at least 2 per axis, at most {MAX_GRID_SAMPLES} in all)")


def from_xarray(ds: Any, u: Optional[str] = None, v: Optional[str] = None, *,
                departure: Any = None, origin: Optional[Tuple[float, float]] = None,
                depth: Optional[float] = None, land: str = "still",
                spacing: Optional[float] = None, interpolation: str = "bicubic",
                max_speed: float = 50.0) -> GriddedCurrent:
    """An xarray Dataset of gridded currents as a scenario ``grid`` field.

    ``u``, ``v``: the east and north velocity variables (m/s); by default
    the ones whose ``standard_name`` is ``eastward_sea_water_velocity`` /
    ``northward_sea_water_velocity`` (CMEMS ``uo``/``vo``, HYCOM
    ``water_u``/``water_v``), else ``uo``/``vo``, ``u``/``v``, ``water_u``/``water_v``.

    ``departure``: the data time of scenario time ``t = 0`` (anything
    ``numpy.datetime64`` reads; default the first time); frame times become
    seconds after it (``time_origin``, ``time_step``; irregular times are
    resampled linearly onto the smallest step). ``origin``: (lon, lat) of the
    local frame's origin (default the grid's centre); for a source on
    projected ``x``/``y`` axes in metres it is the (x, y) that becomes (0, 0).
    ``depth``: the level nearest this depth (m, positive down) when the data
    has a depth axis; default the level nearest the surface.

    Longitude/latitude sources are projected (:class:`LocalFrame`) and
    resampled bilinearly onto a regular grid of ``spacing`` metres (default:
    the source's mean spacing along its coarser axis); a projected source
    already regular is taken as it is. NaN samples (land, ``_FillValue``)
    become still water; the land mask is the nearest source sample's, and
    with ``land="obstacles"`` the land cells come back as polygon obstacles
    (rectangles of whole cells). ``interpolation``: ``"bicubic"`` or
    ``"bilinear"``, in space and time.

    Raises :class:`CurrentDataError` (a ``ValueError``) naming the variable,
    coordinate or argument when the dataset cannot be read as currents.
    """
    xarray, _ = _import_data_deps()
    if not isinstance(ds, xarray.Dataset):
        raise CurrentDataError(f"ds: a {type(ds).__name__}, not an xarray.Dataset")
    if land not in ("still", "obstacles"):
        raise CurrentDataError(f"land = {land!r}: must be 'still' or 'obstacles'")
    if interpolation not in ("bicubic", "bilinear"):
        raise CurrentDataError(f"interpolation = {interpolation!r}: must be 'bicubic' or 'bilinear'")
    if spacing is not None and not (math.isfinite(spacing) and spacing > 0):
        raise CurrentDataError(f"spacing = {spacing}: must be finite and > 0 (m)")
    if not (isinstance(max_speed, numbers.Real) and math.isfinite(max_speed) and max_speed > 0):
        raise CurrentDataError(f"max_speed = {max_speed}: must be finite and > 0 (m/s)")
    try:
        # times, _FillValue and packing of a dataset built in memory (files are decoded on opening)
        ds = xarray.decode_cf(ds)
    except (ValueError, TypeError) as e:
        raise CurrentDataError(f"ds: its CF attributes cannot be decoded ({e})") from e
    un = _find(ds, u, _EAST_NAMES, _U_VARS, "u")
    vn = _find(ds, v, _NORTH_NAMES, _V_VARS, "v")
    ua, va = ds[un], ds[vn]
    if ua.dims != va.dims:
        raise CurrentDataError(f"u ({un}) has dimensions {ua.dims} but v ({vn}) {va.dims}")

    # one depth level
    zdim = _axis(ua, "depth")
    if zdim is not None:
        levels = np.asarray(ua[zdim].values, dtype=float) if zdim in ua.coords else np.arange(ua.sizes[zdim], dtype=float)
        if depth is None:
            k = int(np.argmin(np.abs(levels)))
        else:
            if not math.isfinite(depth):
                raise CurrentDataError(f"depth = {depth}: must be finite (m)")
            k = int(np.argmin(np.abs(np.abs(levels) - abs(depth))))
        ua, va = ua.isel({zdim: k}), va.isel({zdim: k})
    elif depth is not None:
        raise CurrentDataError(f"depth = {depth}: {un} has no depth axis (dimensions {ua.dims})")

    tdim = _axis(ua, "time")
    lon_dim, lat_dim = _axis(ua, "lon"), _axis(ua, "lat")
    x_dim, y_dim = _axis(ua, "x"), _axis(ua, "y")
    geographic = lon_dim is not None and lat_dim is not None
    if not geographic and (x_dim is None or y_dim is None):
        raise CurrentDataError(
            f"{un}: dimensions {ua.dims} have no longitude/latitude (units degrees_east/north) "
            "nor projected x/y axes")
    hdims = (lat_dim, lon_dim) if geographic else (y_dim, x_dim)
    extra = [d for d in ua.dims if d not in hdims and d != tdim]
    if extra:
        raise CurrentDataError(f"{un}: dimensions {extra} are neither time, depth nor horizontal; select one value first")
    order = ([tdim] if tdim else []) + list(hdims)
    ud = np.asarray(ua.transpose(*order).values, dtype=float)
    vd = np.asarray(va.transpose(*order).values, dtype=float)
    if tdim is None:
        ud, vd = ud[None], vd[None]

    # times: seconds after departure, on a regular axis
    stamps = _times(ua, tdim)
    if len(stamps) == 0:
        dep = _as_datetime64(departure, "departure") if departure is not None else np.datetime64("NaT", "ns")
        secs = np.zeros(1)
    else:
        dep = _as_datetime64(departure, "departure") if departure is not None else stamps[0]
        secs = (stamps - dep) / np.timedelta64(1, "ns") * 1e-9
        if len(secs) > 1:
            order_t = np.argsort(secs)
            secs, ud, vd = secs[order_t], ud[order_t], vd[order_t]
            if np.any(np.diff(secs) <= 0):
                raise CurrentDataError(f"{tdim}: repeated times")
            if not _regular(secs):
                step = float(np.diff(secs).min())
                grid_t = np.arange(secs[0], secs[-1] + 0.5 * step, step)
                ud = _interp_time(secs, ud, grid_t)
                vd = _interp_time(secs, vd, grid_t)
                secs = grid_t

    # horizontal: to the local metric frame, on a regular grid
    hx = np.asarray(ua[hdims[1]].values, dtype=float)
    hy = np.asarray(ua[hdims[0]].values, dtype=float)
    if geographic:
        hx, ud, vd = _increasing_pair(hx, ud, vd, 2, lon_dim or "longitude")
        hy, ud, vd = _increasing_pair(hy, ud, vd, 1, lat_dim or "latitude")
        if origin is None:
            origin = (float(hx.mean()), float(hy.mean()))
        frame = LocalFrame(origin)
        # longitudes near the origin's (HYCOM writes 0..360)
        hx, ud, vd = _increasing_pair(frame._wrap(hx), ud, vd, 2, lon_dim or "longitude")
        lon_g, lat_g = np.meshgrid(hx, hy)
        px, py = frame.xy(lon_g, lat_g)
        if spacing is None:
            sx = float(np.mean(np.abs(np.diff(px, axis=1))))
            sy = float(np.mean(np.abs(np.diff(py, axis=0))))
            spacing = max(sx, sy)
        x0, x1 = float(px.min()), float(px.max())
        y0, y1 = float(py.min()), float(py.max())
        _check_grid(x1 - x0, y1 - y0, spacing)
        nx = int(math.floor((x1 - x0) / spacing + 1e-9)) + 1
        ny = int(math.floor((y1 - y0) / spacing + 1e-9)) + 1
        gx = x0 + spacing * np.arange(nx)
        gy = y0 + spacing * np.arange(ny)
        qx, qy = np.meshgrid(gx, gy)
        qlon, qlat = frame.lonlat(qx, qy)
        qlon = frame._wrap(qlon)
        mask_src = ~(np.isfinite(ud) & np.isfinite(vd))
        land_mask = _nearest(hx, hy, np.asarray(mask_src.any(axis=0), dtype=bool), qlon, qlat)
        ue = _water_bilinear(hx, hy, ud, mask_src, qlon, qlat)
        vn_ = _water_bilinear(hx, hy, vd, mask_src, qlon, qlat)
        east, north = frame.axes_at(qlon, qlat)
        fx = ue * east[..., 0] + vn_ * north[..., 0]
        fy = ue * east[..., 1] + vn_ * north[..., 1]
        dx = dy = float(spacing)
    else:
        scale_x = _metres(ua[hdims[1]], hdims[1])
        scale_y = _metres(ua[hdims[0]], hdims[0])
        hx, hy = hx * scale_x, hy * scale_y
        hx, ud, vd = _increasing_pair(hx, ud, vd, 2, hdims[1] or "x")
        hy, ud, vd = _increasing_pair(hy, ud, vd, 1, hdims[0] or "y")
        if origin is None:
            origin = (float(hx.mean()), float(hy.mean()))
        frame = _ProjectedFrame(origin)
        mask_src = ~(np.isfinite(ud) & np.isfinite(vd))
        if spacing is None and _regular(hx) and _regular(hy):
            gx, gy = hx - origin[0], hy - origin[1]
            dx, dy = float(np.diff(gx).mean()), float(np.diff(gy).mean())
            fx, fy = np.where(mask_src, 0.0, ud), np.where(mask_src, 0.0, vd)
            land_mask = np.asarray(mask_src.any(axis=0), dtype=bool)
        else:
            step = spacing if spacing is not None else float(max(np.diff(hx).min(), np.diff(hy).min()))
            _check_grid(float(hx[-1] - hx[0]), float(hy[-1] - hy[0]), step)
            gx = np.arange(hx[0], hx[-1] + 1e-9 * step, step) - origin[0]
            gy = np.arange(hy[0], hy[-1] + 1e-9 * step, step) - origin[1]
            qx, qy = np.meshgrid(gx + origin[0], gy + origin[1])
            fx = _water_bilinear(hx, hy, ud, mask_src, qx, qy)
            fy = _water_bilinear(hx, hy, vd, mask_src, qx, qy)
            land_mask = _nearest(hx, hy, np.asarray(mask_src.any(axis=0), dtype=bool), qx, qy)
            dx = dy = float(step)
    fx = np.where(land_mask[None], 0.0, fx)
    fy = np.where(land_mask[None], 0.0, fy)
    top = float(max(np.abs(fx).max(initial=0.0), np.abs(fy).max(initial=0.0)))
    if top > max_speed:
        raise CurrentDataError(
            f"{un}/{vn}: a speed of {top:g} m/s exceeds {max_speed:g} m/s (units {ua.attrs.get('units')!r}: m/s expected)")

    field_: Dict[str, Any] = {
        "kind": "grid",
        "origin": [float(gx[0]), float(gy[0])],
        "spacing": [dx, dy],
        "interpolation": interpolation,
    }
    nyg, nxg = fx.shape[1], fx.shape[2]
    if len(secs) > 1:
        field_.update(shape=[nxg, nyg, len(secs)], time_origin=float(secs[0]),
                      time_step=float(secs[1] - secs[0]),
                      vx=np.round(fx, 6).tolist(), vy=np.round(fy, 6).tolist())
    else:
        field_.update(shape=[nxg, nyg], vx=np.round(fx[0], 6).tolist(), vy=np.round(fy[0], 6).tolist())
    xs = np.asarray(float(gx[0]) + dx * np.arange(nxg), dtype=np.float64)
    ys = np.asarray(float(gy[0]) + dy * np.arange(nyg), dtype=np.float64)
    obstacles = _land_rectangles(land_mask, xs, ys, dx, dy) if land == "obstacles" else []
    return GriddedCurrent(field=field_, frame=frame, land=land_mask, times=np.asarray(secs, dtype=float),
                          departure=dep, obstacles=obstacles)


def from_netcdf(path: Any, u: Optional[str] = None, v: Optional[str] = None, **kwargs: Any) -> GriddedCurrent:
    """:func:`from_xarray` of a NetCDF file (read with xarray's netCDF4 engine,
    CF conventions decoded: times, ``_FillValue``, ``scale_factor``/``add_offset``)."""
    xarray, _ = _import_data_deps()
    try:
        ds = xarray.open_dataset(path, engine="netcdf4")
    except (OSError, ValueError) as e:
        raise CurrentDataError(f"path = {str(path)!r}: cannot be read as NetCDF ({e})") from e
    with ds:
        return from_xarray(ds.load(), u, v, **kwargs)


# ---------------------------------------------------------------- helpers


class _ProjectedFrame(LocalFrame):
    """The frame of a source already on projected metric axes: a shift by
    ``origin`` (its x, y), no geography."""

    def __init__(self, origin: Tuple[float, float]):  # noqa: D107 - no projection
        self.origin = (float(origin[0]), float(origin[1]))

    def __repr__(self) -> str:
        return f"_ProjectedFrame(origin=({self.origin[0]!r}, {self.origin[1]!r}))"

    def xy(self, lon: Any, lat: Any) -> Tuple[Array, Array]:
        return (np.asarray(lon, dtype=float) - self.origin[0], np.asarray(lat, dtype=float) - self.origin[1])

    def lonlat(self, x: Any, y: Any) -> Tuple[Array, Array]:
        return (np.asarray(x, dtype=float) + self.origin[0], np.asarray(y, dtype=float) + self.origin[1])

    def axes_at(self, lon: Any, lat: Any) -> Tuple[Array, Array]:
        shape = np.broadcast(np.asarray(lon), np.asarray(lat)).shape
        return (np.broadcast_to(np.array([1.0, 0.0]), shape + (2,)).copy(),
                np.broadcast_to(np.array([0.0, 1.0]), shape + (2,)).copy())

    def max_distortion(self, lon: Any, lat: Any) -> float:
        return 0.0


def _metres(coord: Any, name: Optional[str]) -> float:
    units = str(coord.attrs.get("units", "m")).strip().lower()
    factor = {"m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
              "km": 1000.0, "kilometer": 1000.0, "kilometers": 1000.0, "kilometre": 1000.0}.get(units)
    if factor is None:
        raise CurrentDataError(f"{name}: units {units!r} are not metres or kilometres")
    return factor


def _increasing_pair(axis: Array, a: Array, b: Array, dim: int, name: str) -> Tuple[Array, Array, Array]:
    ax, a2 = _increasing(axis, a, dim, name)
    if ax is not axis:
        b = np.flip(b, axis=dim)
    return ax, a2, b


def _interp_time(src: Array, data: Array, dst: Array) -> Array:
    i = np.clip(np.searchsorted(src, dst) - 1, 0, len(src) - 2)
    f = np.clip((dst - src[i]) / (src[i + 1] - src[i]), 0.0, 1.0)[:, None, None]
    out: Array = data[i] * (1 - f) + data[i + 1] * f
    return out


def _nearest(src_x: Array, src_y: Array, mask: NDArray[np.bool_], qx: Array, qy: Array) -> NDArray[np.bool_]:
    i = np.clip(np.searchsorted(src_x, qx), 1, len(src_x) - 1)
    i = np.where(np.abs(qx - src_x[i - 1]) <= np.abs(src_x[i] - qx), i - 1, i)
    j = np.clip(np.searchsorted(src_y, qy), 1, len(src_y) - 1)
    j = np.where(np.abs(qy - src_y[j - 1]) <= np.abs(src_y[j] - qy), j - 1, j)
    out: NDArray[np.bool_] = mask[j, i]
    return out


def series_at(current: Dict[str, Any], states: Any, times: Any) -> Tuple[Array, Array]:
    """The current ``(cx, cy)`` at each knot's position and time (the water
    the boat sails in): arrays of the knots' count."""
    from ._boatsqp import current_at

    s = np.asarray(states, dtype=float)
    t = np.asarray(times, dtype=float)
    cx = np.empty(len(s))
    cy = np.empty(len(s))
    for k in range(len(s)):
        a, b = current_at(current, s[k, 0], s[k, 1], float(t[k]))
        cx[k], cy[k] = float(a), float(b)
    return cx, cy


def varies_in_time(current: Optional[Dict[str, Any]]) -> bool:
    """Whether a scenario ``current`` changes with time (a grid with frames,
    a tidal field with constituents or over one that does)."""
    if not current:
        return False
    kind = current.get("kind", "none")
    if kind == "grid":
        return len(current.get("shape", [])) == 3
    if kind == "tidal":
        return bool(current.get("constituents")) or varies_in_time(current.get("base"))
    return False


__all__ = [
    "CurrentDataError",
    "GriddedCurrent",
    "LocalFrame",
    "from_netcdf",
    "from_xarray",
    "series_at",
    "varies_in_time",
]
