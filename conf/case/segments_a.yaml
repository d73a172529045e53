# Segment A of every DLC (8 samples): the sensitivity points of the paper sweep (conf/point/).
name: segments_A
samples: "segments:A"
