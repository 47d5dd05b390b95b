# Vehicle library (contract §4). Every number has a `sources` entry (key -> citation).
#
# Seeds (in /work/shared/seeds/):
#   [Chen2020]  Chen et al., "Field measurement and model prediction of rail corrugation"
#               (Beijing metro line 4), Table 2 "main parameters of models 1-3".
#   [SSFST]     "Field Measurement and Mechanism Analysis of Rail Corrugation on Steel Spring
#               Floating Slab Track Section" (Suzhou line 2), §3.1.
#   [Tianjin]   "Cause Analysis of Rail Corrugation Based on Stick-slip Characteristics",
#               Table 1 (metro type-A vehicle, after its ref. [23]) and §3.4.
# Standards and published data:
#   [GB50157]   GB 50157 Code for design of metro: type-A car bogie wheelbase 2.5 m, bogie
#               centres 15.7 m; type-B car 2.2-2.3 m and 12.6 m; new wheel 840 mm; design
#               axle load A <= 16 t, B <= 14 t.
#   [ToyoDenki] Toyo Denki drive-gear unit specification samples (toyodenki.co.jp, "gear"):
#               single-stage helical; high-speed 81/29 = 2.79 with 860 mm wheels; subway
#               97/16 = 6.06 with 860 mm wheels.
# Conventions: g = 9.80665 m/s^2; "per wheelset" = both axle boxes of one axle;
# primary_suspension values are per axle box (the seeds' "primary suspension alone").

beijing_metro_b:
  description: Beijing metro line 4 B-type car (seed Chen 2020, Table 2)
  wheelset_offsets_m: [0.0, 2.3, 12.6, 14.9]
  wheel_radius_m: 0.42
  gear_teeth: 97
  wheel_profile: LM
  wheelset_mass_kg: 1365
  sprung_mass_per_wheelset_kg: 8220
  axle_load_n: 94000
  car_body_mass_kg: 25020
  bogie_mass_kg: 2028
  primary_suspension:
    vertical_stiffness_n_per_m: 7.40e+5
    vertical_damping_ns_per_m: 15626
    lateral_stiffness_n_per_m: 3.43e+6
    longitudinal_stiffness_n_per_m: 4.85e+6
  sources:
    wheelset_offsets_m: "bogie wheelbase 2.3 m: Chen2020 Table 2 'Wheelbase of bogie 2300 mm'; bogie centres 12.6 m: not in the seed, standard B-type car (GB50157); offsets = [0, 2.3, 12.6, 12.6+2.3]"
    wheel_radius_m: "not in the seed; new B-type metro wheel 840 mm (GB50157), LM profile rolling radius 0.42 m"
    gear_teeth: "assumed: the seed gives no drive data; representative single-stage metro drive 97/16 = 6.06 (ToyoDenki subway sample), axle gear 97 teeth. Replace with the fleet's gearbox data when known"
    wheel_profile: "Chen2020 Table 2 'Profile of tread: LM-type worn profile'"
    wheelset_mass_kg: "Chen2020 Table 2 'Mass of wheelset 1365 kg'"
    sprung_mass_per_wheelset_kg: "derived: axle_load_n/g - wheelset mass = 94000/9.80665 - 1365 = 8220 kg. The tare car of Table 2 gives (25020 + 2*2028)/4 = 7269 kg; the 951 kg difference per wheelset (3.8 t per car) is the passenger load of the Simpack load case"
    axle_load_n: "Chen2020 Table 2 'Axle load (from Simpack simulation) on tangential track 47000 N' (OCR-garbled row) read as the vertical load per axle box, consistent with the curved-track axle-box loads of the same table (outer 49800 N, inner 45900 N); axle load = 2*47000 = 94000 N"
    car_body_mass_kg: "Chen2020 Table 2 'Mass of car body 25020 kg'"
    bogie_mass_kg: "Chen2020 Table 2 'Mass of bogie 2028 kg'"
    primary_suspension.vertical_stiffness_n_per_m: "Chen2020 Table 2 'Vertical stiffness of primary suspension alone 740 kN/m' = 7.40e5 N/m"
    primary_suspension.vertical_damping_ns_per_m: "Chen2020 Table 2 'Vertical damping of primary suspension alone 15.626 kNs/m' = 15626 N*s/m"
    primary_suspension.lateral_stiffness_n_per_m: "Chen2020 Table 2 'Lateral stiffness of primary suspension alone 3430 kN/m' = 3.43e6 N/m"
    primary_suspension.longitudinal_stiffness_n_per_m: "Chen2020 Table 2 'Longitudinal stiffness of primary suspension alone 4850 kN/m' = 4.85e6 N/m"

metro_b:
  description: B-type metro car, Suzhou line 2 (seed SSFST, §3.1)
  wheelset_offsets_m: [0.0, 2.2, 12.6, 14.8]
  wheel_radius_m: 0.42
  gear_teeth: 97
  wheel_profile: LM
  wheelset_mass_kg: 1420
  sprung_mass_per_wheelset_kg: 7000
  axle_load_n: 82572
  primary_suspension:
    vertical_stiffness_n_per_m: 7.40e+5
    vertical_damping_ns_per_m: 15626
    lateral_stiffness_n_per_m: 3.43e+6
    longitudinal_stiffness_n_per_m: 4.85e+6
  sources:
    wheelset_offsets_m: "not in the seed; standard B-type car (GB50157): bogie wheelbase 2.2 m, bogie centres 12.6 m; offsets = [0, 2.2, 12.6, 14.8]"
    wheel_radius_m: "not in the seed; new B-type metro wheel 840 mm (GB50157), LM profile rolling radius 0.42 m"
    gear_teeth: "assumed: the seed gives no drive data; representative single-stage metro drive 97/16 = 6.06 (ToyoDenki subway sample), axle gear 97 teeth"
    wheel_profile: "SSFST §3.1 'B-type metro wheelset with LM wear-type tread'"
    wheelset_mass_kg: "SSFST §3.1 'of which the mass is 1420 kg'"
    sprung_mass_per_wheelset_kg: "SSFST §3.1 'The 7000 kg mass on each single-stage suspension is reduced and connected to the axle by a spring'; read as 7000 kg per wheelset (the model's one suspension per wheelset). Reading it per axle box would give (2*7000+1420)*g = 151 kN, above the 14 t B-type design axle load (GB50157)"
    axle_load_n: "derived: (1420 + 7000) kg * 9.80665 = 82572 N (8.4 t, a tare B-type car)"
    primary_suspension.vertical_stiffness_n_per_m: "assumed: the SSFST seed gives none; B-type car value of Chen2020 Table 2 (740 kN/m)"
    primary_suspension.vertical_damping_ns_per_m: "assumed: the SSFST seed gives none; B-type car value of Chen2020 Table 2 (15.626 kNs/m)"
    primary_suspension.lateral_stiffness_n_per_m: "assumed: the SSFST seed gives none; B-type car value of Chen2020 Table 2 (3430 kN/m)"
    primary_suspension.longitudinal_stiffness_n_per_m: "assumed: the SSFST seed gives none; B-type car value of Chen2020 Table 2 (4850 kN/m)"

metro_a:
  description: Type-A metro car, Tianjin 6A train (seed Tianjin, Table 1)
  wheelset_offsets_m: [0.0, 2.5, 15.7, 18.2]
  wheel_radius_m: 0.42
  gear_teeth: 97
  wheel_profile: LM
  wheelset_mass_kg: 1420
  sprung_mass_per_wheelset_kg: 8720
  axle_load_n: 99439
  car_body_mass_kg: 26040
  bogie_mass_kg: 4420
  primary_suspension:
    vertical_stiffness_n_per_m: 1.3e+6
    vertical_damping_ns_per_m: 2400
    lateral_stiffness_n_per_m: 5.47e+5
    longitudinal_stiffness_n_per_m: 5.47e+5
  sources:
    wheelset_offsets_m: "Tianjin Table 1 'wheel-base bogie d_w 2.5 m', 'length between bogie pivot centers d_bc 15.7 m'; offsets = [0, 2.5, 15.7, 18.2]"
    wheel_radius_m: "Tianjin §3.4 'nominal rolling circle radius of the wheel is 420 mm'"
    gear_teeth: "assumed: the seed gives no drive data; representative single-stage metro drive 97/16 = 6.06 (ToyoDenki subway sample), axle gear 97 teeth"
    wheel_profile: "Tianjin §3.1 'four wheelsets with LM profiles', §3.4 'LM wear type'"
    wheelset_mass_kg: "assumed: Tianjin Table 1 omits the wheelset mass; same as shanghai_metro (also a type-A car, contract §4: 1420 kg)"
    sprung_mass_per_wheelset_kg: "derived from Tianjin Table 1: (body 26040 + 2 * bogie 4420) / 4 wheelsets = 8720 kg (tare car)"
    axle_load_n: "derived: (1420 + 8720) kg * 9.80665 = 99439 N (tare)"
    car_body_mass_kg: "Tianjin Table 1 'body mass m_v 26040 kg'"
    bogie_mass_kg: "Tianjin Table 1 'bogie mass m_b 4420 kg'"
    primary_suspension.vertical_stiffness_n_per_m: "Tianjin Table 1 's_pv 1.3e6 N/m'"
    primary_suspension.vertical_damping_ns_per_m: "Tianjin Table 1 'd_pv 2400 N*s/m'"
    primary_suspension.lateral_stiffness_n_per_m: "Tianjin Table 1 's_pt 5.47e5 N/m' (transverse)"
    primary_suspension.longitudinal_stiffness_n_per_m: "Tianjin Table 1 's_pl 5.47e5 N/m'"

shanghai_metro:
  description: Shanghai metro type-A car (sprung mass 8720 kg, wheelset 1420 kg; contract §4)
  wheelset_offsets_m: [0.0, 2.5, 15.7, 18.2]
  wheel_radius_m: 0.42
  gear_teeth: 97
  wheel_profile: LM
  wheelset_mass_kg: 1420
  sprung_mass_per_wheelset_kg: 8720
  axle_load_n: 99439
  primary_suspension:
    vertical_stiffness_n_per_m: 1.3e+6
    vertical_damping_ns_per_m: 2400
    lateral_stiffness_n_per_m: 5.47e+5
    longitudinal_stiffness_n_per_m: 5.47e+5
    lateral_damping_ns_per_m: 1500
    longitudinal_damping_ns_per_m: 1500
  sources:
    wheelset_offsets_m: "Shanghai metro lines run type-A cars: bogie wheelbase 2.5 m, bogie centres 15.7 m (GB50157; same as Tianjin Table 1)"
    wheel_radius_m: "new type-A metro wheel 840 mm (GB50157), LM rolling radius 0.42 m"
    gear_teeth: "assumed: no seed gives drive data; representative single-stage metro drive 97/16 = 6.06 (ToyoDenki subway sample), axle gear 97 teeth"
    wheel_profile: "assumed: LM worn profile, as for all Chinese metro cars in the seeds (Chen2020 Table 2, SSFST §3.1, Tianjin §3.4)"
    wheelset_mass_kg: "contract §4 (shanghai_metro: wheelset 1420 kg); no seed covers Shanghai"
    sprung_mass_per_wheelset_kg: "contract §4 (sprung mass 8720 kg); equals the type-A tare value (26040 + 2*4420)/4 of Tianjin Table 1"
    axle_load_n: "derived: (1420 + 8720) kg * 9.80665 = 99439 N"
    primary_suspension.vertical_stiffness_n_per_m: "issue 3, Shanghai braking case: primary kv 1.3e6 N/m (= Tianjin Table 1 type-A value)"
    primary_suspension.vertical_damping_ns_per_m: "issue 3, Shanghai braking case: primary cv 2400 Ns/m (= Tianjin Table 1)"
    primary_suspension.lateral_stiffness_n_per_m: "issue 3, Shanghai braking case: primary kl 5.47e5 N/m (= Tianjin Table 1)"
    primary_suspension.longitudinal_stiffness_n_per_m: "issue 3, Shanghai braking case: primary klong = kl 5.47e5 N/m"
    primary_suspension.lateral_damping_ns_per_m: "issue 3, Shanghai braking case: primary cl 1500 Ns/m"
    primary_suspension.longitudinal_damping_ns_per_m: "issue 3, Shanghai braking case: primary clong = cl 1500 Ns/m"

crh3:
  description: CRH3 (Siemens Velaro CN) high-speed car, 860 mm wheels, 155 kN axle load (contract §4)
  wheelset_offsets_m: [0.0, 2.5, 17.375, 19.875]
  wheel_radius_m: 0.43
  gear_teeth: 81
  wheel_profile: S1002CN
  wheelset_mass_kg: 2000
  sprung_mass_per_wheelset_kg: 13806
  axle_load_n: 155000
  primary_suspension:
    vertical_stiffness_n_per_m: 1.0e+6
    vertical_damping_ns_per_m: 1.0e+4
    lateral_stiffness_n_per_m: 4.5e+6
    longitudinal_stiffness_n_per_m: 1.2e+7
  brake_discs: 3
  sources:
    brake_discs: "issue 3 (high-speed case): 'three brake discs on the axle'"
    wheelset_offsets_m: "published CRH3/Velaro geometry: bogie wheelbase 2.5 m, bogie centres 17.375 m; offsets = [0, 2.5, 17.375, 19.875]"
    wheel_radius_m: "contract §4 '860 mm wheels' -> 0.43 m (published Velaro-family new wheels are 920 mm; 860 mm is a part-worn wheel)"
    gear_teeth: "published CRH3 gear ratio 2.79; realised as 81/29 (ToyoDenki high-speed sample: single-stage helical 81/29 = 2.79 with 860 mm wheels); axle gear 81 teeth"
    wheel_profile: "published: CRH3 wheels are turned to S1002CN"
    wheelset_mass_kg: "assumed: no seed covers CRH3; order of a high-speed wheelset with axle-mounted brake discs (about 2 t)"
    sprung_mass_per_wheelset_kg: "derived: 155000/9.80665 - 2000 = 13806 kg"
    axle_load_n: "contract §4 (crh3: 155 kN axle load)"
    primary_suspension.vertical_stiffness_n_per_m: "assumed: typical swing-arm high-speed bogie, about 1 MN/m per axle box; no seed covers CRH3"
    primary_suspension.vertical_damping_ns_per_m: "assumed: typical primary vertical damper, about 10 kN*s/m per axle box"
    primary_suspension.lateral_stiffness_n_per_m: "assumed: typical swing-arm rubber joint, about 4.5 MN/m per axle box"
    primary_suspension.longitudinal_stiffness_n_per_m: "assumed: typical swing-arm rubber joint, about 12 MN/m per axle box (stiff, for high-speed stability)"
