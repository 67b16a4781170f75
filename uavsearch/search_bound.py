"""How much can any team detect? A search-theory upper estimate for a scenario (Koopman; Stone, *Theory of Optimal
Search*), to tell a learner's shortfall from the game's own limit.

The estimate gives the team every advantage: sensors that detect as well as their lateral-range curve says with no
overlap between tracks, the whole mission after the transit spent searching, the buoys laid on the densest ground at
the start, credit for the target's own motion (UAV sweep rates at the sum of the two speeds; each buoy its disc plus
the band 2 r v T the target's motion carries through it), and a target distribution that stays the circular normal
of its start. Under a cookie-cutter sensor the
best a swept area A can do on a circular normal of sigma is the mass of the disc of area A around the mean,
1 - exp(-A / (2 pi sigma^2)). Koopman's random-search law, 1 - (1 + sqrt(A / (pi sigma^2))) exp(-sqrt(...)), is
what an uncoordinated search gets on the same ground.
"""

from __future__ import annotations

import math

import numpy as np

from uavsearch.scenario import Scenario


def sweep_width_km(step_km: float, sensors: list[tuple[float, float]], samples: int = 4001) -> float:
    """Effective sweep width W (km) of a unit that glimpses once every ``step_km`` along a straight track with
    cookie-cutter sensors ``[(radius_km, pd per glimpse), ...]``: the integral over lateral offset x of
    P(detect | x) = 1 - prod_s (1 - pd_s)^(n_s(x)), with n_s(x) = 2 sqrt(r_s^2 - x^2) / step_km glimpses in range."""
    reach = max(r for r, _ in sensors)
    x = np.linspace(-reach, reach, samples)
    miss = np.ones_like(x)
    for r, pd in sensors:
        glimpses = 2.0 * np.sqrt(np.maximum(r * r - x * x, 0.0)) / step_km
        miss *= (1.0 - pd) ** glimpses
    return float(np.trapezoid(1.0 - miss, x))


def detection_bound(sc: Scenario) -> dict:
    """The upper estimate for ``sc`` (see the module's docstring). Returns the swept area (km^2, UAVs and buoys),
    sigma (km, the spread of the UUV's start around the datum), the cookie-cutter bound and Koopman's random-search
    figure, as probabilities of detection within T_max."""
    step_km = sc.uav.speed_kmh * sc.step_min / 60.0
    width = sweep_width_km(step_km, [(sc.uav.camera.radius_km, sc.uav.camera.pd), (sc.uav.mad.radius_km, sc.uav.mad.pd)])
    transit_min = math.hypot(sc.datum_km[0] - sc.red_start_km[0], sc.datum_km[1] - sc.red_start_km[1]) / (
        sc.uav.speed_kmh / 60.0)
    search_min = max(sc.t_max_min - transit_min, 0.0)
    uav_area = sc.n_uavs * width * (sc.uav.speed_kmh + sc.uuv.speed_kmh) / 60.0 * search_min
    r = sc.helicopter.buoy.radius_km
    buoy_area = sc.n_helicopters * sc.helicopter.sonar_buoys * (math.pi * r**2 + 2.0 * r * sc.uuv.speed_kmh / 60.0 * search_min)
    area = uav_area + buoy_area
    sigma = max(sc.intel_error_km, 1e-9)
    ratio = area / (math.pi * sigma**2)
    return {"sweep_width_km": width, "search_min": search_min, "uav_area_km2": uav_area, "buoy_area_km2": buoy_area,
            "sigma_km": sigma, "cookie_cutter": 1.0 - math.exp(-ratio / 2.0),
            "random_search": 1.0 - (1.0 + math.sqrt(ratio)) * math.exp(-math.sqrt(ratio))}


def main(argv: list[str] | None = None) -> int:
    """``python -m uavsearch.search_bound [--scenario NAME|YAML] [--level N]``: print the estimate as Markdown."""
    import argparse

    from uavsearch.scenario import load_scenario

    p = argparse.ArgumentParser(prog="python -m uavsearch.search_bound", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="surveillance", help="a shipped scenario name or a YAML path")
    p.add_argument("--level", type=int, default=1)
    args = p.parse_args(argv)
    b = detection_bound(load_scenario(args.scenario, args.level))
    print("| quantity | value |\n|---|---|")
    for k, v in b.items():
        print(f"| {k} | {v:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
