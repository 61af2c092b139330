"""boatsqp.currents: CF NetCDF currents to a scenario ``grid`` field.

Round trips (a field sampled from an analytic one, written to NetCDF, read
back: equal at the samples, within a stated tolerance between them), the
projection's distortion against the bound its docstring states, files laid
out as CMEMS and HYCOM lay theirs out, land as still water and as
obstacles, errors that name what is wrong, and the shipped estuary sample
and scenario (made by scripts/make_estuary.py).
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path
from typing import Any, Callable, Tuple

import numpy as np
import pytest

import boatsqp
import checker
from conftest import assert_verified, result_content

xr = pytest.importorskip("xarray", reason="the data extra (bash scripts/python_env.sh installs it)")
pyproj = pytest.importorskip("pyproj")
from boatsqp import currents  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
SAMPLE = REPO / "data" / "estuary.nc"
ESTUARY = REPO / "scenarios" / "estuary.json"

# Between samples, the bicubic field differs from the analytic one it was
# sampled from by at most this (m/s), 0.6 % of its peak, for the smooth field
# below (a radian of its shortest wave spans 8 grid cells, its period 24
# frame steps; Catmull-Rom is third order: 3.7e-3 measured at 4800 points).
BETWEEN_TOL = 5e-3
# A source on longitude/latitude is resampled bilinearly onto a metric grid:
# its samples agree with the analytic field to within this (m/s), away from
# the coast (within two cells of land the water-only interpolation is first
# order: it is excluded).
RESAMPLED_TOL = 5e-3


def offshore(land: np.ndarray, cells: int = 2) -> np.ndarray:
    """Water samples at least ``cells`` cells from any land sample."""
    near = land.copy()
    for _ in range(cells):
        grown = near.copy()
        grown[1:] |= near[:-1]
        grown[:-1] |= near[1:]
        grown[:, 1:] |= near[:, :-1]
        grown[:, :-1] |= near[:, 1:]
        near = grown
    return ~near


def analytic(x: Any, y: Any, t: Any) -> Tuple[np.ndarray, np.ndarray]:
    """A smooth current that swirls and reverses: (u east, v north), m/s."""
    s = np.cos(2 * np.pi * np.asarray(t) / 21600.0)
    u = 0.8 * s * np.cos(np.asarray(y) / 400.0) + 0.1 * np.sin(np.asarray(x) / 500.0)
    v = 0.5 * s * np.sin(np.asarray(x) / 600.0) - 0.2
    return u, v


def write(ds: Any, path: Path, encoding: Any = None) -> Path:
    ds.to_netcdf(path, engine="netcdf4", encoding=encoding)
    return path


def projected_dataset() -> Any:
    x = np.arange(-1000.0, 1000.1, 50.0)
    y = np.arange(-600.0, 600.1, 50.0)
    hours = np.arange(0.0, 3.01, 0.25)
    X, Y = np.meshgrid(x, y)
    u = np.stack([analytic(X, Y, h * 3600.0)[0] for h in hours])
    v = np.stack([analytic(X, Y, h * 3600.0)[1] for h in hours])
    return xr.Dataset(
        {"u": (("time", "y", "x"), u, {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"}),
         "v": (("time", "y", "x"), v, {"standard_name": "northward_sea_water_velocity", "units": "m s-1"})},
        coords={"time": ("time", hours, {"units": "hours since 2026-03-01 12:00:00", "standard_name": "time"}),
                "x": ("x", x / 1000.0, {"standard_name": "projection_x_coordinate", "units": "km"}),
                "y": ("y", y, {"standard_name": "projection_y_coordinate", "units": "m"})},
        attrs={"Conventions": "CF-1.8"})


def at(field: Any, x: Any, y: Any, t: float) -> Tuple[np.ndarray, np.ndarray]:
    return boatsqp.current_at(field, np.asarray(x, dtype=float), np.asarray(y, dtype=float), t)


def test_projected_round_trip_equal_at_samples_and_close_between(tmp_path: Path) -> None:
    path = write(projected_dataset(), tmp_path / "projected.nc")
    g = currents.from_netcdf(path, departure="2026-03-01T12:30:00", origin=(0.0, 0.0))
    f = g.field
    assert f["kind"] == "grid" and len(f["shape"]) == 3
    assert f["time_step"] == pytest.approx(900.0) and f["time_origin"] == pytest.approx(-1800.0)
    assert f["spacing"] == pytest.approx([50.0, 50.0]) and f["origin"] == pytest.approx([-1000.0, -600.0])
    sc = boatsqp.Scenario.from_dict({"current": f, "start": [0, 0, 0, 0, 0, 0], "goal": [10, 0, 0, 0, 0, 0],
                           "horizon": {"steps": 10, "dt": 1.0}})  # the field is a valid scenario current
    assert sc.current["shape"] == f["shape"]
    X, Y = np.meshgrid(g.x(), g.y())
    for n in (0, 3, 12):
        t = f["time_origin"] + n * f["time_step"]
        cx, cy = at(f, X, Y, t)
        u, v = analytic(X, Y, t + 1800.0)
        assert np.abs(cx - u).max() <= 1e-6 and np.abs(cy - v).max() <= 1e-6
    rng = np.random.default_rng(15)
    px = rng.uniform(-950, 950, 400)
    py = rng.uniform(-550, 550, 400)
    worst = 0.0
    for t in rng.uniform(-1800.0, 9000.0, 12):
        cx, cy = at(f, px, py, float(t))
        u, v = analytic(px, py, t + 1800.0)
        worst = max(worst, float(np.abs(cx - u).max()), float(np.abs(cy - v).max()))
    assert worst <= BETWEEN_TOL, worst
    # and it is interpolation, not luck: linear in time and space is worse
    lin = currents.from_netcdf(path, departure="2026-03-01T12:30:00", origin=(0.0, 0.0),
                               interpolation="bilinear").field
    cx, _ = at(lin, px, py, 1234.0)
    u, _ = analytic(px, py, 1234.0 + 1800.0)
    assert np.abs(cx - u).max() > worst


def lonlat_dataset(origin: Tuple[float, float], lon_name: str = "longitude", lat_name: str = "latitude",
                   lon_offset: float = 0.0) -> Tuple[Any, currents.LocalFrame]:
    frame = currents.LocalFrame(origin)
    lat = origin[1] + np.arange(-0.01, 0.01001, 0.0005)
    lon = origin[0] + np.arange(-0.016, 0.01601, 0.0008)
    LON, LAT = np.meshgrid(lon, lat)
    x, y = frame.xy(LON, LAT)
    east, north = frame.axes_at(LON, LAT)
    hours = np.arange(0.0, 4.0)
    u = np.empty((len(hours), len(lat), len(lon)))
    v = np.empty_like(u)
    for k, h in enumerate(hours):
        fx, fy = analytic(x, y, h * 3600.0)
        u[k] = fx * east[..., 0] + fy * east[..., 1]
        v[k] = fx * north[..., 0] + fy * north[..., 1]
    ds = xr.Dataset(
        {"u": (("time", lat_name, lon_name), u), "v": (("time", lat_name, lon_name), v)},
        coords={"time": ("time", hours, {"units": "hours since 2026-01-01", "standard_name": "time"}),
                lat_name: (lat_name, lat, {"units": "degrees_north"}),
                lon_name: (lon_name, lon + lon_offset, {"units": "degrees_east"})})
    return ds, frame


def test_lonlat_round_trip_is_resampled_onto_the_metric_frame(tmp_path: Path) -> None:
    origin = (-70.2, 43.65)
    ds, frame = lonlat_dataset(origin)
    g = currents.from_netcdf(write(ds, tmp_path / "ll.nc"), origin=origin)
    f = g.field
    assert f["spacing"][0] == pytest.approx(f["spacing"][1])
    X, Y = np.meshgrid(g.x(), g.y())
    cx, cy = at(f, X, Y, 3600.0)
    u, v = analytic(X, Y, 3600.0)
    assert max(np.abs(cx - u).max(), np.abs(cy - v).max()) <= RESAMPLED_TOL
    # and the frame's own helpers agree with the data's coordinates
    x, y = frame.xy(origin[0] + 0.01, origin[1])
    lon, lat = frame.lonlat(x, y)
    assert float(lon) == pytest.approx(origin[0] + 0.01, abs=1e-9) and float(lat) == pytest.approx(origin[1], abs=1e-9)


def test_distortion_within_the_stated_bound() -> None:
    # the docstring: |scale - 1| <= (d / R)^2 / 6 at distance d from the origin
    origin = (-4.0, 50.35)
    frame = currents.LocalFrame(origin)
    geod = pyproj.Geod(ellps="WGS84")
    for half in (0.02, 0.1, 1.0):  # a few km to ~100 km
        lon = origin[0] + np.linspace(-half * 1.6, half * 1.6, 9)
        lat = origin[1] + np.linspace(-half, half, 9)
        LON, LAT = np.meshgrid(lon, lat)
        x, y = frame.xy(LON, LAT)
        d = float(np.hypot(x, y).max())
        bound = (d / currents.EARTH_RADIUS) ** 2 / 6.0
        distortion = frame.max_distortion(LON, LAT)
        assert 0.0 < distortion <= 1.05 * bound, (half, distortion, bound)
        # distances between far corners, metric against geodesic
        _, _, s = geod.inv(LON[0, 0], LAT[0, 0], LON[-1, -1], LAT[-1, -1])
        metric = math.hypot(float(x[-1, -1] - x[0, 0]), float(y[-1, -1] - y[0, 0]))
        assert abs(metric / s - 1.0) <= 1.05 * bound


def test_velocity_components_are_turned_into_the_frame() -> None:
    # the module docstring: 10 km east of the origin at 52 N, true north is
    # 0.11 degrees west of +y (meridian convergence, ~ dlon sin(lat))
    frame = currents.LocalFrame((0.0, 52.0))
    lon, lat = frame.lonlat(10_000.0, 0.0)
    east, north = frame.axes_at(lon, lat)
    tilt = math.degrees(math.atan2(float(north[0]), float(north[1])))
    assert tilt == pytest.approx(-float(lon) * math.sin(math.radians(52.0)), rel=0.01)
    assert -0.12 < tilt < -0.11
    assert float(np.dot(east, north)) == pytest.approx(0.0, abs=1e-6)
    # a current due north there has a -x component in the frame
    ds = xr.Dataset(
        {"u": (("lat", "lon"), np.zeros((3, 3)), {"standard_name": "eastward_sea_water_velocity"}),
         "v": (("lat", "lon"), np.ones((3, 3)), {"standard_name": "northward_sea_water_velocity"})},
        coords={"lat": ("lat", float(lat) + np.array([-0.001, 0.0, 0.001]), {"units": "degrees_north"}),
                "lon": ("lon", float(lon) + np.array([-0.001, 0.0, 0.001]), {"units": "degrees_east"})})
    f = currents.from_xarray(ds, origin=(0.0, 52.0)).field
    assert len(f["shape"]) == 2
    cx, cy = at(f, 10_000.0, 0.0, 0.0)
    assert float(cx) == pytest.approx(math.sin(math.radians(tilt)), rel=0.02) and float(cy) == pytest.approx(1.0, abs=1e-5)


def cmems_dataset(origin: Tuple[float, float]) -> Any:
    """As Copernicus Marine serves currents: uo/vo float32 with a _FillValue,
    dims time x depth x latitude x longitude, hours since 1950, depth positive down."""
    ds, _ = lonlat_dataset(origin)
    u = ds["u"].values
    v = ds["v"].values
    u4 = np.stack([u, 0.5 * u], axis=1).astype(np.float32)
    v4 = np.stack([v, 0.5 * v], axis=1).astype(np.float32)
    u4[:, :, :3, :4] = np.nan  # a patch of land
    v4[:, :, :3, :4] = np.nan
    hours = (np.datetime64("2026-01-01T00") - np.datetime64("1950-01-01T00")) / np.timedelta64(1, "h")
    return xr.Dataset(
        {"uo": (("time", "depth", "latitude", "longitude"), u4,
                {"standard_name": "eastward_sea_water_velocity", "long_name": "Eastward velocity",
                 "units": "m s-1", "valid_min": -10.0, "valid_max": 10.0}),
         "vo": (("time", "depth", "latitude", "longitude"), v4,
                {"standard_name": "northward_sea_water_velocity", "long_name": "Northward velocity",
                 "units": "m s-1"}),
         "thetao": (("time", "depth", "latitude", "longitude"), np.full(u4.shape, 12.0, np.float32),
                    {"standard_name": "sea_water_potential_temperature", "units": "degrees_C"})},
        coords={"time": ("time", hours + np.arange(4.0),
                         {"standard_name": "time", "units": "hours since 1950-01-01", "calendar": "gregorian",
                          "axis": "T"}),
                "depth": ("depth", np.array([0.494, 1.541], np.float32),
                          {"standard_name": "depth", "units": "m", "positive": "down", "axis": "Z"}),
                "latitude": ("latitude", ds.latitude.values.astype(np.float32),
                             {"standard_name": "latitude", "units": "degrees_north", "axis": "Y"}),
                "longitude": ("longitude", ds.longitude.values.astype(np.float32),
                              {"standard_name": "longitude", "units": "degrees_east", "axis": "X"})},
        attrs={"Conventions": "CF-1.6", "source": "MOI GLO12", "title": "daily mean fields"})


def test_cmems_layout_loads(tmp_path: Path) -> None:
    origin = (-4.5, 48.3)
    enc = {k: {"_FillValue": np.float32(np.nan)} for k in ("uo", "vo", "thetao")}
    path = write(cmems_dataset(origin), tmp_path / "cmems.nc", enc)
    g = currents.from_netcdf(path, origin=origin, departure="2026-01-01T01:00:00", land="obstacles")
    f = g.field
    assert f["time_origin"] == pytest.approx(-3600.0) and f["time_step"] == pytest.approx(3600.0)
    X, Y = np.meshgrid(g.x(), g.y())
    cx, cy = at(f, X, Y, 0.0)
    u, v = analytic(X, Y, 3600.0)
    water = offshore(g.land)
    assert g.land.any() and water.sum() > 0.8 * water.size
    assert max(np.abs(cx - u)[water].max(), np.abs(cy - v)[water].max()) <= RESAMPLED_TOL + 1e-6
    # still water on land (to rounding: the interpolant passes through its samples)
    assert np.abs(cx[g.land]).max() <= 1e-12 and np.abs(cy[g.land]).max() <= 1e-12
    assert g.obstacles and all(o["shape"] == "polygon" for o in g.obstacles)
    # the deeper level on request: half the speed
    deep = currents.from_netcdf(path, origin=origin, departure="2026-01-01T01:00:00", depth=1.5).field
    dx, _ = at(deep, X, Y, 0.0)
    assert np.abs(dx - 0.5 * cx)[water].max() <= 1e-5


def hycom_dataset(origin: Tuple[float, float]) -> Any:
    """As HYCOM's THREDDS serves currents: water_u/water_v as int16 with
    scale_factor 0.001 and _FillValue/missing_value -30000, dims time x depth x
    lat x lon, longitudes in 0..360, hours since 2000-01-01."""
    ds, _ = lonlat_dataset(origin, "lon", "lat", lon_offset=360.0)
    u = ds["u"].values
    v = ds["v"].values
    u4 = np.stack([u, u * 0.8, u * 0.3], axis=1)
    v4 = np.stack([v, v * 0.8, v * 0.3], axis=1)
    u4[:, :, -2:, -5:] = np.nan
    v4[:, :, -2:, -5:] = np.nan
    hours = (np.datetime64("2026-01-01T00") - np.datetime64("2000-01-01T00")) / np.timedelta64(1, "h")
    attrs = {"long_name": "Eastward Water Velocity", "standard_name": "eastward_sea_water_velocity",
             "units": "m/s", "NAVO_code": 17}
    return xr.Dataset(
        {"water_u": (("time", "depth", "lat", "lon"), u4, attrs),
         "water_v": (("time", "depth", "lat", "lon"), v4,
                     dict(attrs, long_name="Northward Water Velocity",
                          standard_name="northward_sea_water_velocity", NAVO_code=18))},
        coords={"time": ("time", hours + np.arange(4.0),
                         {"long_name": "Valid Time", "units": "hours since 2000-01-01 00:00:00",
                          "calendar": "gregorian", "axis": "T", "NAVO_code": 13}),
                "depth": ("depth", np.array([0.0, 2.0, 4.0]),
                          {"long_name": "Depth", "standard_name": "depth", "units": "m", "positive": "down",
                           "axis": "Z"}),
                "lat": ("lat", ds.lat.values, {"long_name": "Latitude", "standard_name": "latitude",
                                               "units": "degrees_north", "axis": "Y"}),
                "lon": ("lon", ds.lon.values, {"long_name": "Longitude", "standard_name": "longitude",
                                               "units": "degrees_east", "axis": "X", "modulo": "360 degrees"})},
        attrs={"Conventions": "CF-1.0", "source": "HYCOM archive file", "institution": "Naval Oceanographic Office"})


def test_hycom_layout_loads(tmp_path: Path) -> None:
    origin = (-70.2, 43.65)  # given in -180..180; the file's longitudes are 0..360
    packed = {"dtype": "int16", "scale_factor": 0.001, "add_offset": 0.0, "_FillValue": np.int16(-30000)}
    path = write(hycom_dataset(origin), tmp_path / "hycom.nc", {"water_u": packed, "water_v": packed})
    with xr.open_dataset(path, engine="netcdf4", mask_and_scale=False) as raw:
        assert raw["water_u"].dtype == np.int16  # the test file is packed as HYCOM packs
    g = currents.from_netcdf(path, origin=origin, departure=np.datetime64("2026-01-01T02:00"))
    f = g.field
    assert f["time_origin"] == pytest.approx(-7200.0)
    X, Y = np.meshgrid(g.x(), g.y())
    assert abs(float(g.x().mean())) < 100.0 and abs(float(g.y().mean())) < 100.0, "longitudes wrapped"
    cx, cy = at(f, X, Y, 0.0)
    u, v = analytic(X, Y, 7200.0)
    water = offshore(g.land)
    assert g.land.any() and water.sum() > 0.8 * water.size
    # packing rounds to 1 mm/s
    assert max(np.abs(cx - u)[water].max(), np.abs(cy - v)[water].max()) <= RESAMPLED_TOL + 1e-3


def test_land_obstacles_cover_exactly_the_land_cells() -> None:
    g = currents.from_netcdf(SAMPLE, departure="2026-06-21T05:00:00", origin=(-4.0, 50.35), land="obstacles")
    assert g.land.any() and (~g.land).any()
    X, Y = np.meshgrid(g.x(), g.y())
    inside = np.zeros(X.shape, bool)
    for o in g.obstacles:
        pts = np.asarray(o["points"])
        (x0, y0), (x1, y1) = pts.min(axis=0), pts.max(axis=0)
        inside |= (X > x0) & (X < x1) & (Y > y0) & (Y < y1)
    assert np.array_equal(inside, g.land)
    # merged into rectangles: far fewer obstacles than land cells
    assert len(g.obstacles) < g.land.sum() / 4


def test_sample_is_cf_and_tidal() -> None:
    with xr.open_dataset(SAMPLE, engine="netcdf4") as ds:
        assert ds.attrs["Conventions"].startswith("CF-")
        assert ds["u"].attrs["standard_name"] == "eastward_sea_water_velocity"
        assert ds.sizes["time"] == 25 and np.isnat(ds.time.values).sum() == 0
        step = np.diff(ds.time.values) / np.timedelta64(1, "h")
        assert np.allclose(step, 1.0)
        assert np.isnan(ds["u"].values).any(), "land is masked"
    g = currents.from_netcdf(SAMPLE, origin=(-4.0, 50.35))
    # in the river, the flow reverses over the day (ebb west, flood east)
    f = g.field
    x, y = -200.0, 0.0
    series = [float(at(f, x, y, t)[0]) for t in g.times]
    assert max(series) > 0.3 and min(series) < -0.3, series


def test_bad_input_names_the_argument(tmp_path: Path) -> None:
    ds = projected_dataset()
    cases: list[Tuple[Callable[[], Any], str]] = [
        (lambda: currents.from_xarray(ds.rename({"u": "speed_east"}).drop_vars("v")), "u"),
        (lambda: currents.from_xarray(ds, u="nope"), "u = 'nope'"),
        (lambda: currents.from_xarray(ds, land="rocks"), "land = 'rocks'"),
        (lambda: currents.from_xarray(ds, depth=5.0), "depth = 5.0"),
        (lambda: currents.from_xarray(ds, departure="yesterday"), "departure = 'yesterday'"),
        (lambda: currents.from_xarray(ds, spacing=-1.0), "spacing = -1.0"),
        # a millimetre over the source asked numpy for terabytes; a spacing
        # wider than the source left one sample, refused later as the shape
        (lambda: currents.from_xarray(ds, spacing=1e-3), "spacing = 0.001: a grid of"),
        (lambda: currents.from_xarray(ds, spacing=1e7), "at least 2 per axis"),
        (lambda: currents.from_xarray(ds, max_speed=-1.0), "max_speed = -1.0"),
        (lambda: currents.from_xarray(ds.assign(u=ds.u * 100.0)), "exceeds"),
        (lambda: currents.from_xarray(ds.isel(x=[0])), "x: 1 value"),
        (lambda: currents.from_netcdf(tmp_path / "missing.nc"), "missing.nc"),
        (lambda: currents.LocalFrame((0.0, 95.0)), "latitude = 95.0"),
        (lambda: currents.from_xarray(ds.to_array()), "not an xarray.Dataset"),
    ]
    for call, says in cases:
        with pytest.raises(currents.CurrentDataError) as e:
            call()
        assert says in str(e.value), (says, str(e.value))
        assert isinstance(e.value, ValueError)


def test_lonlat_helpers_make_a_scenario() -> None:
    frame = currents.LocalFrame((-4.0, 50.35))
    start = frame.state(-4.0, 50.35, heading=math.pi / 2)
    assert start[:2] == pytest.approx([0.0, 0.0], abs=1e-9) and start[2] == pytest.approx(math.pi / 2)
    goal = frame.goal(-3.99, 50.35, heading=None)
    assert goal[2] is None and goal[3:] == [0.0, 0.0, 0.0]
    # 0.01 degrees of longitude at 50.35 N is ~711 m east
    assert goal[0] == pytest.approx(711.0, rel=2e-3) and abs(goal[1]) < 1.0
    circle = frame.circle(-3.995, 50.3505, 10.0)
    poly = frame.polygon([(-3.997, 50.349), (-3.996, 50.349), (-3.996, 50.3495)])
    sc = boatsqp.Scenario.from_dict({"start": start, "goal": goal, "horizon": {"steps": 10, "dt": 1.0},
                           "obstacles": [circle, poly]})
    assert len(sc.obstacles) == 2
    with pytest.raises(currents.CurrentDataError, match="radius"):
        frame.circle(-3.995, 50.3505, -1.0)


def load_maker() -> Any:
    spec = importlib.util.spec_from_file_location("make_estuary", REPO / "scripts" / "make_estuary.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_shipped_estuary_scenario_is_what_the_sample_gives() -> None:
    maker = load_maker()
    assert json.loads(json.dumps(maker.make_scenario(SAMPLE))) == json.loads(ESTUARY.read_text())


def test_shipped_estuary_scenario_solves() -> None:
    sc = boatsqp.Scenario.from_file(ESTUARY)
    assert currents.varies_in_time(sc.current)
    r = boatsqp.solve(sc, time_limit=600.0)
    assert r.success, r.message
    # the independent checker, with the field at each knot's time (tests/tidal.rs has the Rust
    # checker verify it too) ...
    assert_verified(ESTUARY, r)
    # ... and the same plan in the tide of an hour later does not keep the dynamics: the checker
    # reads the field at each knot's time, not at t = 0
    later = json.loads(ESTUARY.read_text())
    later["current"]["time_origin"] = later["current"].get("time_origin", 0.0) - 3600.0
    v = checker.check(later, result_content(r))
    assert not v.ok and v.violated("dynamics"), str(v)
    dt = r.dt
    worst = 0.0
    for k in range(len(r.inputs)):
        f = boatsqp.dynamics(r.states[k], r.inputs[k], sc.boat, sc.current, k * dt)
        worst = max(worst, float(np.abs(r.states[k + 1] - r.states[k] - dt * np.asarray(f)).max()))
    assert worst <= 1e-6, worst
    cx, cy = currents.series_at(sc.current, r.states, r.times)
    assert cx.shape == (len(r.states),) and np.hypot(cx, cy).max() > 0.1


# ---------------------------------------------------------------- pictures

TIDE = {"kind": "tidal", "base": {"kind": "river", "vmax": 1.0, "half_width": 80.0, "angle": math.pi / 2},
        "constituents": [{"amplitude": 1.0, "period": 100.0}]}


def crossing(current: Any) -> Tuple[Any, Tuple[np.ndarray, np.ndarray]]:
    """A scenario across the tidal river and a straight, steady crossing (no solve)."""
    sc = boatsqp.Scenario.from_dict({"name": "tidal_turn", "current": current, "start": [0, -60, 0, 0, 0, 0],
                                     "goal": [0, 60, 0, 0, 0, 0], "horizon": {"steps": 75, "dt": 1.0}})
    t = np.arange(76.0)
    states = np.zeros((76, 6))
    states[:, 1] = -60.0 + 1.6 * t
    states[:, 4] = 1.6
    return sc, (t, states)


def test_current_at_the_boat_is_plotted_at_each_knots_time() -> None:
    plot = pytest.importorskip("boatsqp.plot")
    sc, traj = crossing(TIDE)
    fig = plot.plot_current_at_boat(sc, traj)
    top = fig.axes[0]
    east = next(line for line in top.get_lines() if line.get_label() == "east (cx)")
    want = [float(boatsqp.current_at(TIDE, s[0], s[1], t)[0]) for t, s in zip(*traj)]
    np.testing.assert_allclose(east.get_ydata(), want)
    assert max(want) > 0.3 and min(want) < -0.3  # the tide turns under the boat
    # the plan: the quiver at the chosen time, and arrows at the boat at the knots' times
    ax = plot.plot_plan(sc, traj, current_time=50.0)
    quivers = [c for c in ax.collections if c.__class__.__name__ == "Quiver"]
    assert len(quivers) == 2
    labels = [q.get_label() for q in quivers]
    assert any("at t = 50 s" in lab for lab in labels) and any("knot's time" in lab for lab in labels)
    # a steady field draws no knot arrows
    steady = plot.plot_plan(crossing({"kind": "uniform", "vx": 0.5})[0], traj)
    assert len([c for c in steady.collections if c.__class__.__name__ == "Quiver"]) == 1


def test_animation_arrows_move_with_the_tide(tmp_path: Path) -> None:
    plot = pytest.importorskip("boatsqp.plot")
    image = pytest.importorskip("PIL.Image")

    def changed_pixels(current: Any, name: str) -> np.ndarray:
        sc, traj = crossing(current)
        path = plot.animate(sc, traj, tmp_path / name, max_frames=6, dpi=50)
        with image.open(path) as gif:
            gif.seek(0)
            first = np.asarray(gif.convert("RGB"), dtype=int)
            gif.seek(gif.n_frames - 1)
            last = np.asarray(gif.convert("RGB"), dtype=int)
        return np.asarray(np.abs(first - last).sum(axis=-1) > 30)

    # the same tide frozen at its t = 0 strength: the first frames are alike
    frozen = dict(TIDE, constituents=[], mean=1.0)
    moving, still = changed_pixels(TIDE, "tide.gif"), changed_pixels(frozen, "frozen.gif")
    # the boat, its trail and the clock change in both; the arrows only in the tide
    only_tide = int((moving & ~still).sum())
    assert only_tide > 300, (only_tide, int(moving.sum()), int(still.sum()))


def test_the_core_import_needs_numpy_only() -> None:
    # matplotlib (plot extra) and xarray/pyproj/netCDF4 (data extra) load on first use only
    import subprocess
    import sys

    code = ("import sys, boatsqp; boatsqp.currents.varies_in_time({'kind': 'none'}); "
            "print(sorted(m for m in ('matplotlib', 'xarray', 'pyproj', 'netCDF4') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_irregular_times_are_resampled_linearly() -> None:
    ds = projected_dataset().isel(time=[0, 4, 12])  # 0, 1 and 3 hours after 12:00
    f = currents.from_xarray(ds, origin=(0.0, 0.0)).field
    assert f["shape"][2] == 4 and f["time_step"] == pytest.approx(3600.0) and f["time_origin"] == 0.0
    x, y = 120.0, -40.0
    u1 = float(at(f, x, y, 3600.0)[0])
    u3 = float(at(f, x, y, 3 * 3600.0)[0])
    # the new frame at 2 h is the mean of its neighbours at 1 h and 3 h
    assert float(at(f, x, y, 2 * 3600.0)[0]) == pytest.approx(0.5 * (u1 + u3), abs=1e-5)
    assert u1 == pytest.approx(float(analytic(x, y, 3600.0)[0]), abs=BETWEEN_TOL)
