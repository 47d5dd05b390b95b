uint8 LEVEL_NONE=0                 # a withdrawal: the earlier alert with this alert_id no longer stands
uint8 LEVEL_ADVISORY=1
uint8 LEVEL_WARNING=2
uint8 LEVEL_CRITICAL=3
std_msgs/Header header
string alert_id                    # stable: same run + section + rail -> same id
string line_id
string section_id
float64 chainage_start_m
float64 chainage_end_m
string rail                        # "inner" | "outer" on curves, "left" | "right" on tangent track
uint8 level
float64 risk_score                 # 0..1
float64 speed_mps                  # mean over the passage
float64 dominant_frequency_hz
float64 wavelength_mm              # speed / frequency
float64 peak_psd_db                # 10*log10(PSD / 1 (m/s^2)^2/Hz)
float64 peak_prominence_db         # above the local spectral baseline
float64 matched_mode_frequency_hz  # NaN when no unstable mode matched
float64 matched_mode_damping_ratio # effective damping ratio of that mode (< 0 unstable); NaN when none
string summary                     # one human sentence
