"""Named activation presets from the paper."""

#: the paper's Table 2 activation sets (LCA, IA, PCA, CT, TA)
ACTIVATION_SETS = {
    "I": (0.50, 0.50, 0.00, 0.10, 0.25),
    "II": (0.40, 0.40, 0.00, 0.15, 0.40),
    "III": (0.80, 0.80, 0.20, 0.25, 0.60),
}
