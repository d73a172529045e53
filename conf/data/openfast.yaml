# OpenFAST output files instead of the built-in simulator: one file per DLC of the matrix
# (DLC1.outb, DLC2.outb, ...), each read by
#   workbench.data.openfast.openfast_folder_record(dir, dlc, pattern=..., channel_map=...)
# into a 40 Hz record (resampled if the file's step differs; derivatives from the file's
# platform velocity channels, else central differences; everything recorded in attributes).
source: openfast
dir: ???              # folder with the files, e.g. ../shared/data/openfast-iea15
pattern: "{dlc}.outb" # file name with {dlc}; without .out/.outb, .outb then .out are tried
channel_map: {}       # target -> file channel name (or list of names), overrides the aliases,
                      # e.g. {Wind1VelX: RtVAvgxh, TTDspFA: YawBrTDxt, PtfmSurge_dot: []}
                      # ([] for a derivative: take it from the differentiator, not the file)
angular_rates: euler  # PtfmRVxi/yi/zi converted exactly to Euler-angle rates; "inertial": raw
