//! Latency benchmark (DESIGN 4/8).
