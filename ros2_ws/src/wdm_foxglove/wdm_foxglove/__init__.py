"""Live view of the WDM rig in Foxglove (WebSocket bridge, layout)."""
