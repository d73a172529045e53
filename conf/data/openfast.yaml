# OpenFAST output files instead of the built-in simulator: one file per DLC of the matrix
# (DLC1.outb, DLC2.outb, ...), each read by
#   workbench.data.openfast.openfast_folder_record(dir, dlc, pattern=..., channel_map=...)
# into a 40 Hz record (resampled if the file's step differs; derivatives from the file's
# platform velocity channels, else central differences; everything recorded in attributes).
source: openfast
dir: ???              # folder with the files, e.g. ../shared/data/openfast-iea15
pattern: "{dlc}.outb" # file name with {dlc}; without .out/.outb, .outb then .out are tried
channel_map: null     # target -> file channel name (or list of names), overrides the aliases,
                      # e.g. {Wind1VelX: RtVAvgxh, TTDspFA: YawBrTDxt, PtfmSurge_dot: []}
                      # ([] for a derivative: take it from the differentiator, not the file)
angular_rates: euler  # PtfmRVxi/yi/zi converted exactly to Euler-angle rates; "inertial": raw
# Your own runs (any file names, lengths and output steps; workbench.data.catalogue):
cases: null           # case file (YAML/CSV: file, t0, t1, label[, group, description, wave,
                      # hs, tp, wind, wind_mean]); default cases.yaml|yml|csv in dir, else one
                      # sample per file: the last 40 s after the warm-up
warmup_s: 60.0        # start-up transient never in a zero-config segment, s
segment_s: 40.0       # zero-config segment length, s
