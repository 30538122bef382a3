"""Host-side I2C transports, each an :class:`~drivers.i2c.I2CBus`: Linux i2c-dev and the Bus Pirate."""
