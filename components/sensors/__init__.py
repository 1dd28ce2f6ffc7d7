"""Sensor blocks: GNSS position, compass, gyro (seeded noise, bias, quantisation), transport delay.

``BLOCKS`` maps each block's registry name (its FMU file stem) to "module:Class".
"""
BLOCKS: dict[str, str] = {
    "gnss": "components.sensors.navigation:Gnss",
    "compass": "components.sensors.navigation:Compass",
    "gyro": "components.sensors.navigation:Gyro",
    "transport_delay": "components.sensors.delay:TransportDelay",
    "transport_delay_3": "components.sensors.delay:TransportDelay3",
}
