"""furuta_hw_bridge: Bridge between the topic contract and a real pendulum over a serial line."""
