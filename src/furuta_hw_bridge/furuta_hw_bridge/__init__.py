"""furuta_hw_bridge: Bridge between the topic contract and a real Furuta pendulum over a serial line."""
