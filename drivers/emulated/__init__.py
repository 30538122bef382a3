"""Register-level emulated chips behind an emulated I2C bus."""
