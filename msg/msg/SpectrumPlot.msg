# The spectra of one (section passage, rail, sensor) as explicit x/y arrays, for plotting
# tools: Foxglove's Plot panel draws y = .time_psd_db[:] against x = .frequency_hz[:] of the
# latest message (x-axis value type "Message path"). The PSDs of the SectionSpectrum of the
# same passage, rail and sensor in dB, reduced as report.html's curves are: bins k >= 1 in at
# most 600 groups spaced evenly on a log axis, each group's largest bin kept (a narrow peak
# keeps its height); bins without power are left out. The arrays of a pair have one length;
# x ascending; the distance arrays cover wavelengths of 10 mm to 2 m.
std_msgs/Header header
string line_id
string section_id
uint32 passage                     # as SectionSpectrum.passage
string rail                        # "inner" | "outer" | "left" | "right"
string sensor_id
float64 speed_mps                  # mean over the passage
uint8 level                        # SectionSpectrum.LEVEL_*
float64[] frequency_hz             # time-domain bins k * time_bin_hz kept, ascending
float32[] time_psd_db              # 10*log10(PSD / 1 (m/s^2)^2/Hz) at those bins
float64[] wavelength_mm            # distance-domain bins 1000 / (k * distance_bin_per_m) kept, 10..2000 mm, ascending
float32[] distance_psd_db          # 10*log10(PSD / 1 (m/s^2)^2/(cycle/m)) at those bins
float64[] peak_frequency_hz        # the dominant peaks and vehicle signatures, as in SectionSpectrum
float64[] peak_wavelength_mm
float64[] peak_psd_db
