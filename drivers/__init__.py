"""Everything that touches an I2C bus: the bus interface, its transports and the chip drivers."""
