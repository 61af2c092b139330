"""Make the project's estuary sample and the scenario that sails in it.

    .venv/bin/python scripts/make_estuary.py            # writes both
    .venv/bin/python scripts/make_estuary.py --check    # compares with the shipped ones

1. ``data/estuary.nc``: a small CF-1.8 NetCDF file of a made-up estuary at
   50.35 N, 4.00 W, laid out as ocean models publish currents: eastward and
   northward velocity ``u``, ``v`` (``standard_name``
   ``eastward_sea_water_velocity`` ...) on ``time`` x ``depth`` x
   ``latitude`` x ``longitude``, hourly frames over a day, two depth levels,
   land masked as ``_FillValue``, packed as int16 with ``scale_factor``
   (as CMEMS packs). A tidal river (M2 and S2 constituents on a river's own
   outflow, speed rising as the channel narrows) runs west into the sea
   through a coastline, and an alongshore tidal stream runs in the sea.
2. ``scenarios/estuary.json``: a boat entering the river mouth from the sea
   as the ebb slackens, its current read back from that file with
   ``boatsqp.currents.from_netcdf`` (the frames around the trip, land as
   polygon obstacles), start and goal given in longitude/latitude.

Needs the ``data`` extra (``bash scripts/python_env.sh`` installs it).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "data" / "estuary.nc"
SCENARIO = ROOT / "scenarios" / "estuary.json"

ORIGIN = (-4.0, 50.35)  # lon, lat of the local frame's origin
M2, S2 = 12.4206, 12.0  # periods, hours
DEPARTURE = "2026-06-21T05:00:00"


def coast_x(y: np.ndarray) -> np.ndarray:
    """The coastline: sea west of it (m, local frame)."""
    return -500.0 + 80.0 * np.sin(y / 300.0)


def channel(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre line y, its slope and the half width of the river at x (m)."""
    yc = 120.0 * np.sin((x + 500.0) / 700.0)
    slope = 120.0 / 700.0 * np.cos((x + 500.0) / 700.0)
    half = 160.0 + 200.0 * np.exp(-np.clip(x + 500.0, 0.0, None) / 400.0)
    return yc, slope, half


def river_strength(hours: np.ndarray) -> np.ndarray:
    """Downstream (ebb) flow scale, m/s: the river's own outflow and the tide."""
    return (0.3 + 1.1 * np.cos(2 * np.pi * (hours - 2.0) / M2)
            + 0.15 * np.cos(2 * np.pi * hours / S2 - 0.6))


def velocity(x: np.ndarray, y: np.ndarray, hours: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Surface (u east, v north) and the land mask at local points."""
    yc, slope, half = channel(x)
    n = y - yc
    sea = x < coast_x(y)
    land = ~sea & (np.abs(n) > half)
    s = float(river_strength(np.array(hours)))
    # in the river: along the channel, downstream (west), faster where narrow
    t_norm = np.sqrt(1.0 + slope**2)
    profile = np.clip(1.0 - (n / half) ** 2, 0.0, None)
    speed = 1.5 * s * (160.0 / half) * profile
    u = -speed / t_norm
    v = -speed * slope / t_norm
    # in the sea: the river's jet spreading from the mouth, and the alongshore stream
    mx, my = -500.0, float(channel(np.array(-500.0))[0])
    dx, dy = x - mx, y - my
    r = np.hypot(dx, dy) + 1.0
    jet = 0.8 * s * np.exp(-r / 700.0) * np.clip(-dx / r, 0.0, None)
    alongshore = 0.5 * math.cos(2 * math.pi * (hours - 5.0) / M2)
    u = np.where(sea, jet * dx / r, u)
    v = np.where(sea, jet * dy / r + alongshore, v)
    return np.where(land, np.nan, u), np.where(land, np.nan, v), land


def make_sample(path: Path) -> None:
    import xarray as xr

    from boatsqp.currents import LocalFrame

    frame = LocalFrame(ORIGIN)
    lat = np.round(np.arange(50.341, 50.3591, 0.0005), 6)
    lon = np.round(np.arange(-4.0210, -3.97899, 0.0008), 6)
    hours = np.arange(25.0)
    depth = np.array([0.5, 8.0])
    lon_g, lat_g = np.meshgrid(lon, lat)
    x, y = frame.xy(lon_g, lat_g)
    east, north = frame.axes_at(lon_g, lat_g)
    u = np.empty((len(hours), len(depth), len(lat), len(lon)))
    v = np.empty_like(u)
    for k, h in enumerate(hours):
        fx, fy, _ = velocity(x, y, float(h))
        # frame components to true east/north (the frame's axes are grid axes)
        ue = fx * east[..., 0] + fy * east[..., 1]
        vn = fx * north[..., 0] + fy * north[..., 1]
        for d, scale in enumerate((1.0, 0.7)):
            u[k, d], v[k, d] = scale * ue, scale * vn
    ds = xr.Dataset(
        {
            "u": (("time", "depth", "latitude", "longitude"), u, {
                "standard_name": "eastward_sea_water_velocity", "long_name": "eastward current",
                "units": "m s-1"}),
            "v": (("time", "depth", "latitude", "longitude"), v, {
                "standard_name": "northward_sea_water_velocity", "long_name": "northward current",
                "units": "m s-1"}),
        },
        coords={
            "time": ("time", hours, {"standard_name": "time", "units": "hours since 2026-06-21 00:00:00",
                                     "calendar": "standard", "axis": "T"}),
            "depth": ("depth", depth, {"standard_name": "depth", "units": "m", "positive": "down", "axis": "Z"}),
            "latitude": ("latitude", lat, {"standard_name": "latitude", "units": "degrees_north", "axis": "Y"}),
            "longitude": ("longitude", lon, {"standard_name": "longitude", "units": "degrees_east", "axis": "X"}),
        },
        attrs={
            "Conventions": "CF-1.8",
            "title": "A made-up estuary: tidal river and alongshore stream (boatsqp sample)",
            "institution": "boatsqp",
            "source": "scripts/make_estuary.py (analytic, not a model run)",
            "comment": "Land is masked with _FillValue. Frames hourly over 2026-06-21.",
        },
    )
    packed = {"dtype": "int16", "scale_factor": 0.001, "add_offset": 0.0, "_FillValue": np.int16(-32767),
              "zlib": True, "complevel": 9}
    path.parent.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(path, engine="netcdf4", format="NETCDF4",
                 encoding={"u": packed, "v": packed, "time": {"dtype": "float64"}})


def make_scenario(sample: Path) -> dict:
    import xarray as xr

    from boatsqp.currents import LocalFrame, from_xarray

    with xr.open_dataset(sample, engine="netcdf4") as ds:
        # the frames around the trip and the water near it
        part = ds.sel(time=slice("2026-06-21T04:00", "2026-06-21T07:00"),
                      longitude=slice(-4.0195, -3.9975), latitude=slice(50.3435, 50.3545)).load()
    g = from_xarray(part, departure=DEPARTURE, origin=ORIGIN, depth=0.0, land="obstacles")
    frame = LocalFrame(ORIGIN)
    start = frame.state(-4.0150, 50.3463, heading=math.radians(70.0))
    goal = frame.goal(-4.0035, 50.3506, heading=math.radians(80.0))
    return {
        "name": "estuary",
        "hull": {"shape": "rectangle"},
        "current": g.field,
        "start": [round(c, 3) for c in start],
        "goal": [None if c is None else round(c, 3) for c in goal],
        "goal_tolerance": [1.0, 1.0, 0.2, 0.2, 0.2, 0.1],
        "horizon": {"steps": 200, "dt": 1.5},
        "obstacles": g.obstacles,
        "clearance": 2.0,
        "costs": {"fuel": 0.0001},
        # 5 s alone on the CI machine kind; room for a loaded one
        "solver": {"time_limit": 120.0},
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="compare with the shipped files instead of writing them")
    args = p.parse_args(argv)
    if args.check:
        want = json.loads(SCENARIO.read_text())
        got = json.loads(json.dumps(make_scenario(SAMPLE)))
        if got != want:
            print(f"{SCENARIO} differs from what {SAMPLE} gives", file=sys.stderr)
            return 1
        print(f"{SCENARIO} is what {SAMPLE} gives")
        return 0
    make_sample(SAMPLE)
    sc = make_scenario(SAMPLE)
    SCENARIO.write_text(json.dumps(sc, separators=(",", ":")) + "\n")
    print(f"wrote {SAMPLE} ({SAMPLE.stat().st_size} bytes) and {SCENARIO} "
          f"({len(sc['obstacles'])} land obstacles, grid {sc['current']['shape']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
