"""Reading what a station is told: station files, strict TOML, limits and calibration files."""
