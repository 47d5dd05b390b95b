# Demo line for `corrmon simulate` and the end-to-end tests (contract §4): five sections over
# 1.25 km with a tight left curve on a floating slab, a braking section, a wide right curve and
# a clean tangent at the end. Pair it with bags/demo_scenario.yaml.
line_id: demo-line
vehicle: metro_b
friction_coefficient: 0.4
sections:
  - id: S01
    start_m: 0.0
    end_m: 250.0
    track_form: dtvi2_short_sleeper
    traction: coasting
    speed_limit_kmh: 80
  - id: S02
    start_m: 250.0
    end_m: 550.0
    radius_m: 350.0
    curve: left
    superelevation_mm: 120
    track_form: ssfst_dtvi2
    traction: coasting
    speed_limit_kmh: 70
  - id: S03
    start_m: 550.0
    end_m: 750.0
    track_form: cologne_egg_slab
    traction: braking
    speed_limit_kmh: 70
  - id: S04
    start_m: 750.0
    end_m: 1050.0
    radius_m: 650.0
    curve: right
    superelevation_mm: 80
    track_form: zx2_monolithic
    traction: traction
    speed_limit_kmh: 75
  - id: S05
    start_m: 1050.0
    end_m: 1250.0
    track_form: dtiii2_ladder
    traction: coasting
    speed_limit_kmh: 80

# Plan position (WGS84), every 50 m along the plan path the curves above make (an illustrative
# site; map outputs use it)
coordinates:
  - {chainage_m: 0.0, lon: 120.5850000, lat: 31.3020000}
  - {chainage_m: 50.0, lon: 120.5855252, lat: 31.3020000}
  - {chainage_m: 100.0, lon: 120.5860505, lat: 31.3020000}
  - {chainage_m: 150.0, lon: 120.5865757, lat: 31.3020000}
  - {chainage_m: 200.0, lon: 120.5871009, lat: 31.3020000}
  - {chainage_m: 250.0, lon: 120.5876262, lat: 31.3020000}
  - {chainage_m: 300.0, lon: 120.5881496, lat: 31.3020325}
  - {chainage_m: 350.0, lon: 120.5886623, lat: 31.3021286}
  - {chainage_m: 400.0, lon: 120.5891538, lat: 31.3022864}
  - {chainage_m: 450.0, lon: 120.5896142, lat: 31.3025027}
  - {chainage_m: 500.0, lon: 120.5900340, lat: 31.3027731}
  - {chainage_m: 550.0, lon: 120.5904047, lat: 31.3030920}
  - {chainage_m: 600.0, lon: 120.5907485, lat: 31.3034329}
  - {chainage_m: 650.0, lon: 120.5910923, lat: 31.3037739}
  - {chainage_m: 700.0, lon: 120.5914362, lat: 31.3041148}
  - {chainage_m: 750.0, lon: 120.5917800, lat: 31.3044557}
  - {chainage_m: 800.0, lon: 120.5921389, lat: 31.3047848}
  - {chainage_m: 850.0, lon: 120.5925262, lat: 31.3050892}
  - {chainage_m: 900.0, lon: 120.5929396, lat: 31.3053672}
  - {chainage_m: 950.0, lon: 120.5933766, lat: 31.3056172}
  - {chainage_m: 1000.0, lon: 120.5938347, lat: 31.3058375}
  - {chainage_m: 1050.0, lon: 120.5943112, lat: 31.3060269}
  - {chainage_m: 1100.0, lon: 120.5947959, lat: 31.3062007}
  - {chainage_m: 1150.0, lon: 120.5952806, lat: 31.3063745}
  - {chainage_m: 1200.0, lon: 120.5957652, lat: 31.3065483}
  - {chainage_m: 1250.0, lon: 120.5962499, lat: 31.3067221}
