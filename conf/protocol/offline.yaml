# Identification source of the models (workbench.estimate): offline = a digital twin
# commissioned with full instrumentation, deployed with fewer sensors. One fixed (A, B) per
# sample from the clean states of the protocol.train_s seconds of record before the filtered
# stretch (EstimationConfig.offline_train_s; the configured model method and rank), never
# refreshed; the filter then runs with the sensor layout given, e.g.
# `protocol=offline sensors.layout=[PtfmSurge,PtfmHeave,PtfmPitch]`.
identify_on: offline
