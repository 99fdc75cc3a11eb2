"""Preset of seed 002's car for the 35-DOF lateral model: a CRH3-type motor car.

Seed 002 names no vehicle data (its vehicle model is in Ling (2012), not reproduced). The
vertical-plane numbers are the published Velaro E (AVE S-103) motor coach of Goicolea (2014),
the family of the CRH3 (Velaro CN) and the preset of :func:`fetrack.vehicle.presets.crh3_car`;
the lateral, longitudinal and roll numbers, which that source does not give, are typical of a
high-speed passenger car and marked assumed, each with where the typical value comes from.
The wheel profile of the preset's contact is S1002 on 60E1 at 1:40 (the CRH3 runs LMA on
CHN60; LMA is not tabulated here — assumed substitute).
"""

from __future__ import annotations

from fetrack.vehicle.base import VehicleParameter
from fetrack.vehicle.lateral_car import LateralCarParameters
from fetrack.vehicle.presets import GOICOLEA, IWNICKI

__all__ = ["crh3_lateral_car"]

TYPICAL = (
    "assumed: typical of a high-speed passenger car (Iwnicki (ed.) 2006, Handbook of Railway "
    "Vehicle Dynamics, CRC, ch. 4–5)"
)
BOX = "assumed: uniform box 25 × 2.95 × 3.0 m, m (w² + h²)/12"


def crh3_lateral_car() -> tuple[LateralCarParameters, tuple[VehicleParameter, ...]]:
    """The CRH3-type car and the source of every number.

    ========================== ====================== =========================================
    parameter                  value                  source
    ========================== ====================== =========================================
    carbody mass, I_yy         47 800 kg, 1.957888e6  Goicolea 2014
    carbody I_xx, I_zz         7.05e4, 1.957888e6     assumed: box; I_zz ≈ I_yy (slender body)
    carbody CoG height         1.5 m                  assumed: typical
    bogie mass, I_yy           3 500 kg, 1 715        Goicolea 2014
    bogie I_xx, I_zz           1 800, 3 500           assumed: typical
    bogie CoG height           0.6 m                  assumed: typical
    wheelset mass              1 800 kg               Goicolea 2014
    wheelset I_xx, I_yy, I_zz  1 000, 120, 1 000      assumed: Manchester benchmark order
    wheel radius               0.46 m                 920 mm wheel of the Velaro/CRH3
    bogie distance, wheelbase  17.375 m, 2.5 m        Goicolea 2014
    primary k_z, c_z per box   1.2e6 N/m, 10e3 N·s/m  Goicolea 2014
    primary k_x, k_y per box   12e6, 5e6 N/m          assumed: typical high-speed bogie
    axle box half spacing      1.0 m                  assumed: typical
    secondary k_z, c_z         350e3 N/m, 20e3 N·s/m  Goicolea 2014 (per air spring)
    secondary k_x, k_y         150e3 N/m              assumed: air-spring shear, typical
    lateral damper c_y         30e3 N·s/m per spring  assumed: typical
    air spring spacing, height 2 × 1.0 m, 0.9 m       assumed: typical
    anti-roll bar              2.5e6 N·m/rad          assumed: typical
    yaw damper                 250e3 N·s/m, ±1.35 m   assumed: linearised, typical
    ========================== ====================== =========================================
    """
    p = LateralCarParameters(
        carbody_mass=47800.0,
        carbody_inertia=(7.05e4, 1.957888e6, 1.957888e6),
        carbody_height=1.5,
        bogie_mass=3500.0,
        bogie_inertia=(1800.0, 1715.0, 3500.0),
        bogie_height=0.6,
        wheelset_mass=1800.0,
        wheelset_inertia=(1000.0, 120.0, 1000.0),
        wheel_radius=0.46,
        bogie_half_distance=17.375 / 2.0,
        half_wheelbase=1.25,
        primary_half_spacing=1.0,
        primary_stiffness=(12e6, 5e6, 1.2e6),
        primary_damping=(0.0, 0.0, 10e3),
        secondary_half_spacing=1.0,
        secondary_height=0.9,
        secondary_stiffness=(150e3, 150e3, 350e3),
        secondary_damping=(0.0, 30e3, 20e3),
        anti_roll_stiffness=2.5e6,
        yaw_damper=250e3,
        yaw_damper_half_spacing=1.35,
        yaw_damper_height=0.6,
    )
    rows = (
        ("carbody_mass", 47800.0, "kg", GOICOLEA, False),
        ("carbody_inertia.yy", 1.957888e6, "kg·m²", GOICOLEA, False),
        ("carbody_inertia.xx", 7.05e4, "kg·m²", BOX, True),
        ("carbody_inertia.zz", 1.957888e6, "kg·m²", TYPICAL + "; I_zz ≈ I_yy", True),
        ("carbody_height", 1.5, "m", TYPICAL, True),
        ("bogie_mass", 3500.0, "kg", GOICOLEA, False),
        ("bogie_inertia.yy", 1715.0, "kg·m²", GOICOLEA, False),
        ("bogie_inertia.xx", 1800.0, "kg·m²", TYPICAL, True),
        ("bogie_inertia.zz", 3500.0, "kg·m²", TYPICAL, True),
        ("bogie_height", 0.6, "m", TYPICAL, True),
        ("wheelset_mass", 1800.0, "kg", GOICOLEA, False),
        ("wheelset_inertia", 1000.0, "kg·m²", IWNICKI + " (order of magnitude)", True),
        ("wheel_radius", 0.46, "m", "920 mm nominal wheel of the Velaro/CRH3", False),
        ("bogie_half_distance", 17.375 / 2.0, "m", GOICOLEA, False),
        ("half_wheelbase", 1.25, "m", GOICOLEA, False),
        ("primary_stiffness.z", 1.2e6, "N/m", GOICOLEA + " (per axle box)", False),
        ("primary_damping.z", 10e3, "N·s/m", GOICOLEA + " (per axle box)", False),
        ("primary_stiffness.x", 12e6, "N/m", TYPICAL, True),
        ("primary_stiffness.y", 5e6, "N/m", TYPICAL, True),
        ("primary_half_spacing", 1.0, "m", TYPICAL, True),
        ("secondary_stiffness.z", 350e3, "N/m", GOICOLEA + " (per air spring)", False),
        ("secondary_damping.z", 20e3, "N·s/m", GOICOLEA + " (per air spring)", False),
        ("secondary_stiffness.xy", 150e3, "N/m", TYPICAL, True),
        ("secondary_damping.y", 30e3, "N·s/m", TYPICAL, True),
        ("secondary_half_spacing", 1.0, "m", TYPICAL, True),
        ("secondary_height", 0.9, "m", TYPICAL, True),
        ("anti_roll_stiffness", 2.5e6, "N·m/rad", TYPICAL, True),
        ("yaw_damper", 250e3, "N·s/m", TYPICAL + "; linearised (no blow-off)", True),
    )
    return p, tuple(VehicleParameter(*r) for r in rows)
