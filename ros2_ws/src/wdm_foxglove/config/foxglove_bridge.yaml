# foxglove_bridge (wdm_foxglove): a Foxglove WebSocket server on the rig computer.
# Connect Foxglove to ws://127.0.0.1:8765 ("Open connection" > "Foxglove WebSocket").
foxglove_bridge:
  ros__parameters:
    address: 127.0.0.1        # this computer only; the lab address (or 0.0.0.0) opens it to the network
    port: 8765                # Foxglove's default
    client_publish: false     # read-only; even when true, never /wdm/wing_cmd
    reliable: true            # KEEP_LAST 100: a slow bridge never blocks the controller
    discovery_period_s: 1.0
