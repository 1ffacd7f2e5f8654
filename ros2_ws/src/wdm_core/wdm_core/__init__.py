"""Pure-Python core of the wind-driven pitch manipulator (WDM) rig.

No rclpy here: the plant model (Eq. (2) of Magill, Komerath & Dorsey), the
servo and encoder models, the plant stepper shared by the ROS simulator and the
batch runner, and the controller math.  SI units throughout (rad, rad/s, N*m,
kg*m^2); degrees only in ``*_deg`` keys of the YAML data files.
"""
