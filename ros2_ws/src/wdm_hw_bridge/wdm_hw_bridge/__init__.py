"""WDM hardware bridge: protocol, backends, safety logic (pure Python) and the ROS node."""
