# Gaussian sensor noise on every state (H = I), sigma = 0.5 in normalized units (the paper's):
# the defaults of workbench.data.SensorModel, whose fields are this group's keys - noise, units
# (normalized, or physical with physical_sigma per state), layout (the measured states; null =
# all 16), dropout_rate, dropout_mean_s, outlier_rate, outlier_sigma, seed (null = 10000 +
# sample number).
