"""Pure numerical methods: arrays in, results out. No I/O, no drivers, no printing."""
