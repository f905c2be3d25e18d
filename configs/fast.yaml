# fastplan configuration: FAST, the 500 m Aperture Spherical radio Telescope (Guizhou).
# Every number the planner uses, with its unit and its source; ASSUMPTION marks a value for which
# no public source was found (plausible, one edit away). Sources are collected in
# ../shared/fast-facts.md of the project's material and in docs/design.md.
# Vectors are plain numbers with the unit in the key name (_m: metres). Site frame: origin at the
# reflector's sphere centre, x east, y north, z up.
version: 1
name: fast

site:
  longitude: 106.856594 deg    # FAST FITS-header specification (sphere centre)
  latitude: 25.652939 deg      # FAST FITS-header specification
  height: 1110.0 m             # above WGS84; ITRF (-1668557.0, 5506838.0, 2744934.0) m, PINT site file

reflector:
  radius: 300 m                # Yao et al. 2020, Table 1
  aperture: 500 m              # diameter of the reflector's rim (the telescope's name); drawings only
  focal_surface_radius: 162.15 m   # Table 1 (R(1-f) = 161.37 m is not it: see paper NOTES.md)
  max_zenith_angle: 40 deg     # Table 1
  full_gain_zenith_angle: 26.4 deg   # asin(250/300) - asin(150/300): beyond it the 300 m illuminated aperture leaves the 500 m dish (Jiang et al. 2020, arXiv 2002.01786)

# The feed's axis against its pointing. radial: along the pointing s = -p/|p| everywhere.
# back_illumination: beyond the full-gain zenith angle FAST leans the feed's axis from the
# radial direction towards the vertical (it looks nearer the dish's centre, so more of the
# illuminated aperture stays on the dish), by the angle of this table, interpolated C2 (0 below
# its first row); the pointing stays radial. 15, 21 and 26 deg at zenith angles 30, 35 and 40
# deg raise the sensitivity by 19, 48 and 100 % (a 2018 thesis on FAST's feed; Yao et al. 2018,
# doi 10.1177/1729881418756695); 0 up to 26.4 deg. See docs/design.md, "Back-illumination".
feed_orientation: back_illumination
back_illumination_deg:              # [zenith angle of the pointing, back-illumination angle]
  - [26.4, 0.0]
  - [30.0, 15.0]
  - [35.0, 21.0]
  - [40.0, 26.0]

cable_robot:
  # Tower exit points, site frame: the FAST model of the CASPR toolbox (after Nan et al. 2011),
  # towers on a 300 m circle, 30 m below the sphere centre.
  towers_m:
    - [259.8076, 150.0, -30.0]
    - [0.0, 300.0, -30.0]
    - [-259.8076, 150.0, -30.0]
    - [-259.8076, -150.0, -30.0]
    - [0.0, -300.0, -30.0]
    - [259.8076, -150.0, -30.0]
  # Cabin anchor points, cabin frame: three points on a 6.5 m circle, each shared by the cables
  # of neighbouring towers (CASPR FAST model).
  anchors_m:
    - [3.25, 5.6292, 0.0]
    - [3.25, 5.6292, 0.0]
    - [-6.5, 0.0, 0.0]
    - [-6.5, 0.0, 0.0]
    - [3.25, -5.6292, 0.0]
    - [3.25, -5.6292, 0.0]
  ab_offset_m: [0.0, 0.0, -1.5]     # anchor-plane centre -> A-B centre, cabin frame. ASSUMPTION
  feed_offset_m: [0.0, 0.0, -3.0]   # A-B centre -> feed phase centre, rotator frame. ASSUMPTION (4.5 m in all)
  cable_linear_density: 10 kg/m     # 46 mm steel rope, up to 6 t for over 600 m (NAOC news 2015)
  cable_ea: 1.0e8 N                 # axial stiffness EA. ASSUMPTION (46 mm steel rope: order 1e8 N)
  tension_min: 120 kN               # working floor: CASPR FAST model's; with rule: optimal the smallest cabin-end tension over the cap is 135.6 kN (docs/design.md, "Statics")
  tension_max: 400 kN               # working limit: about a third of a 45-48 mm 6x19 rope's 1100-1250 kN breaking strength (CASPR's 1200 kN is about the breaking strength); the cap reaches 303 kN
  gravity: 9.7866 m/s^2             # local: international gravity formula at 25.65 N, free-air at 1110 m
  tension_check: error              # error: a tension outside the range fails the plan (exit 1); warn: record it in the metadata

masses:
  # Everything the six cables carry, 30 091.8 kg in all (CASPR FAST model; FAST reports about
  # 30 t), as parts (Yao et al. 2018, doi 10.1177/1729881418756695: the "time-varying
  # barycenter"). frame cabin: centre of mass in the cabin frame from the anchor-plane centre;
  # frame rotator: in the A-B rotator's frame from the A-B centre, turning with both A-B angles
  # (the rotator's own mass is put at its centre, where the frame does not matter). The split
  # and the positions are ASSUMPTIONS (no public breakdown found): the cabin structure's height
  # is chosen so that at zero A-B angles the whole centre of mass is CASPR's, the anchor-plane
  # centre. Sensitivity (the rule built for these parts, the true centre of mass elsewhere):
  # the smallest tension over the cap, 135.8 kN, falls to 121-127 kN 0.5 m higher or lower,
  # 98.5 kN 1 m lower and 76 kN 0.5 m sideways (docs/design.md, "Centre of mass").
  - {name: cabin structure, frame: cabin, mass: 22091.8 kg, position_m: [0.0, 0.0, 0.8963]}  # ASSUMPTION: the rest of the 30 t
  - {name: A-B rotator, frame: rotator, mass: 4000 kg, position_m: [0.0, 0.0, 0.0]}  # ASSUMPTION
  - {name: Stewart platform, frame: rotator, mass: 2800 kg, position_m: [0.0, 0.0, -1.5]}  # ASSUMPTION (the fine-adjustment platform below the A-B rotator)
  - {name: 19-beam receiver, frame: rotator, mass: 1200 kg, position_m: [0.0, 0.0, -3.0]}  # 1.2 t (China Daily, 2018-05-20); at the feed phase centre (feed_offset_m)

pose_distribution:
  # fraction: cabin tilt = fraction x feed tilt, torsion 0 (the simple default).
  # optimal: the cabin tilt that maximises a soft minimum of the catenary tension margins,
  #   fitted smoothly over the focal cap (after Yao et al. 2014, 2018; see docs/design.md).
  rule: optimal
  fraction: 0.35                    # reproduces FAST's cabin 0-14 deg and A-B 0-26 deg over 40 deg (Yao et al. 2014)
  soft_min_width: 20 kN             # smoothness of the optimal rule's soft minimum. ASSUMPTION

cabin:                              # tilt of the cable robot's moving plane. ASSUMPTION (limits)
  max_tilt: 15 deg                  # FAST reports 0-14 deg (Yao et al. 2014)
  rate: 0.1 deg/s
  acceleration: 0.01 deg/s^2
  jerk: 0.002 deg/s^3

ab_rotator:
  alpha: 0 deg                      # axis A along the cabin's y axis. ASSUMPTION (seed gives no value)
  range: 30 deg                     # each axis within +-range. ASSUMPTION (A-B tilt 0-26.4 deg used)
  # Rate limits: ASSUMPTIONS, sized for back-illumination, which turns the A-B rotator by up to
  # 1 + 6.6 = 7.6 times the pointing's own angular motion where the table's ramp is steepest
  # (26.4-30 deg): 10 mm/s^3 of feed jerk in a start or termination is 0.0035 deg/s^3 of
  # pointing and 0.027 deg/s^3 of A-B; a 400 mm/s switch crosses the ramp at up to 1.07 deg/s.
  rate: 1.0 deg/s                   # ASSUMPTION (tracking needs about 0.004 deg/s, 0.03 deg/s in the ramp)
  acceleration: 0.1 deg/s^2         # ASSUMPTION
  jerk: 0.05 deg/s^3                # ASSUMPTION

multibeam:
  range: 90 deg                     # within +-range; the 19-beam pattern repeats every 60 deg. ASSUMPTION
  rate: 0.5 deg/s                   # ASSUMPTION
  acceleration: 0.05 deg/s^2        # ASSUMPTION
  jerk: 0.05 deg/s^3                # ASSUMPTION

winch:
  # Each cable's winch at its tower: limits on what it pays out, the unstrained rope length
  # L0 (not the chord), on the rate of its tower-end tension, and on its power (tension x
  # payout rate, either sign). ASSUMPTIONS: no public figures found. Over the examples (at
  # 1 Hz) the winches reach 0.44 m/s and 0.028 m/s^2 of payout, about 0.8 kN/s of tension rate
  # and 111 kW, all in source switches at 400 mm/s: these limits bind nowhere there, and a
  # payout limit below about 0.4 m/s would set the long switches (docs/design.md, "Winches").
  payout_rate: 0.5 m/s              # ASSUMPTION (FAST's switching speed is 400 mm/s)
  payout_acceleration: 0.05 m/s^2   # ASSUMPTION
  tension_rate: 10 kN/s             # ASSUMPTION
  power: 200 kW                     # ASSUMPTION (about 300 kN x 0.4 m/s = 120 kW in a switch)

receiver:
  # FAST's 19-beam L-band receiver (1.05-1.45 GHz). `beams`: each beam's offset on the sky from
  # the central beam M01 at rotation 0, [east, north] in beam spacings: the FAST user workshop's
  # table (2019: M02 due east of M01 at 5.74 arcmin, the inner ring M02-M07 and the outer ring
  # M08-M19 numbered from east through south), the layout of FAST's own inversion tool
  # (FAST_ResultDataInversTool, as adapted in HiFAST's kypara2radec: the same numbering, horns
  # 0.27 m apart in the focal plane, each beam looking through the sphere centre). At rotation 0
  # the row M08-M02-M01-M05-M14 runs east-west; a request's `rotation` turns the pattern from
  # east towards north (docs/design.md, "Multibeam angle"). The horns sit at
  # r tan(offset) in the focal plane, 0.2708 m apart for 5.74 arcmin (the tool's 0.27 m gives
  # 5.72 arcmin: 0.3 % less; the map's tracks then move by up to 0.03 arcmin).
  beam_spacing: 5.74 arcmin         # between neighbouring beams on the sky, 1.25 GHz (HiFAST, Jing et al. 2024)
  half_power_width: 2.9 arcmin      # of the beam at 1.4 GHz (A&A 2017, aa26794-15, Table 1): info warns of larger gaps
  beams:
    M01: [0.0, 0.0]
    M02: [1.0, 0.0]
    M03: [0.5, -0.8660254038]
    M04: [-0.5, -0.8660254038]
    M05: [-1.0, 0.0]
    M06: [-0.5, 0.8660254038]
    M07: [0.5, 0.8660254038]
    M08: [2.0, 0.0]
    M09: [1.5, -0.8660254038]
    M10: [1.0, -1.7320508076]
    M11: [0.0, -1.7320508076]
    M12: [-1.0, -1.7320508076]
    M13: [-1.5, -0.8660254038]
    M14: [-2.0, 0.0]
    M15: [-1.5, 0.8660254038]
    M16: [-1.0, 1.7320508076]
    M17: [0.0, 1.7320508076]
    M18: [1.0, 1.7320508076]
    M19: [1.5, 0.8660254038]

feed_limits:                        # magnitudes of the feed phase centre's vectors
  observe:      {speed: 50 mm/s, acceleration: 10 mm/s^2, jerk: 10 mm/s^3}   # Table 1 A_max; speed, jerk ASSUMPTION
  start:        {speed: 50 mm/s, acceleration: 10 mm/s^2, jerk: 10 mm/s^3}   # Table 1 A_max; speed, jerk ASSUMPTION
  termination:  {speed: 50 mm/s, acceleration: 10 mm/s^2, jerk: 10 mm/s^3}   # Table 1 A_max; speed, jerk ASSUMPTION
  transition:   {speed: 400 mm/s, acceleration: 15 mm/s^2, jerk: 15 mm/s^3}  # Table 1 A_t-max; speed as switching (Table 1 V_s-max: no data is taken), jerk ASSUMPTION
  switch:       {speed: 400 mm/s, acceleration: 25 mm/s^2, jerk: 5 mm/s^3}   # Table 1 V_s-max, A_s-max; jerk ASSUMPTION

defaults:
  rate: 10 Hz                       # setpoint rate. ASSUMPTION (FAST's control cycle not found)
  atmosphere:                       # ASSUMPTION: barometric pressure at 1110 m; Guizhou is humid
    pressure: 888 hPa
    temperature: 15 degC
    humidity: 0.8
  wavelength: 0.21 m                # radio refraction at 21 cm (ERFA takes micrometres: 210000)
  # iers_table: finals2000A.all     # optional: UT1-UTC and polar motion (else --iers, else the
  #                                 # astropy-iers-data table if installed, else 0 with a warning)

# On the vertical through the sphere centre, 10 m above the zenith point of the focal surface,
# feed level (zero tilt). ASSUMPTION: off the surface so that the switch's line segment is used.
# Above the focal surface the cabin is nearer the towers' height: the cables flatten and
# tensions rise (there by about 15 kN over the cap's); below it they would steepen and slacken.
park_m: [0.0, 0.0, -152.15]

resources:
  max_samples: 5000000              # a plan with more setpoints per topic is refused (exit 2); raise it here

# The shape of the motion profiles. optimal: time-optimal jerk-limited profiles, whose velocity
# changes hold the acceleration limit for a while (trapezoids of acceleration). paper: the
# paper's shape (Yao et al. 2020, Fig. 6, Eq. 17), one triangular acceleration pulse per velocity
# change and a cruise between, for the switches' and parks' line and focal legs, the multibeam's
# turns during them, the start and termination warps and the slowing over the back-illumination
# ramp. What it costs at the switch limits above: a 400 mm/s change takes 2 V / A = 32 s instead
# of V / A + A / J = 21 s, so a leg that reaches full speed 11.0 s more (drift's 276.1 s focal
# switch 287.1 s; the 10 m line from park 56.6 s instead of 46.0 s), a start or termination
# 0-1.3 s more; with the vibration model below, shaped switch legs 4-8 s more. Transitions and
# on/off changes join states that move with the sky, with accelerations that are not zero, where
# the paper's shape is not defined: they keep the general solver and the plan warns (once).
# The input shapers of the vibration model convolve whichever shape is chosen.
# (docs/design.md, "Profile shape".)
profile_shape: optimal

# The cabin's lowest suspension modes (cabin on six cables of over 200 m): per site axis the
# cabin's deviation x from its commanded path obeys x'' + 2 zeta w x' + w^2 x = -a, with a the
# planned acceleration of the cabin centre, for every frequency of the band. Segments that
# accelerate the cabin are shaped so that the modelled oscillation stays within max_residual
# at the start of and throughout every observing segment (docs/design.md, "Vibration").
# vibration: off plans for a rigid cabin (a request's top-level vibration: off does the same).
vibration:
  band: [0.12 Hz, 0.2 Hz]           # Li, Sun, Li & Yao 2024, Universe 10, 450 (identified from the cabin's inertial navigation)
  damping_ratio: 0.004              # the same: "no less than 0.004" (the least damping is the worst case)
  max_residual: 1 mm                # ASSUMPTION: a tenth of FAST's 10 mm RMS feed accuracy, the Stewart platform's 4.8 mm RMS left for the rest
