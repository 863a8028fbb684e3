//! kinkseg-tracking: frame input, locate, link, kink lines (pixels and frames only).
