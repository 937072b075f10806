"""The control chain: motion cueing (MCA) -> motion control (MC) -> closed loop (setups)."""
