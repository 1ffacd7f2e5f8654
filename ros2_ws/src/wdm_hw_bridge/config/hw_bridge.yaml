# hw_bridge parameters (wdm_hw_bridge).  Load with --ros-args --params-file <this file>.
# Angles in degrees (*_deg), times in s, pulse widths in us.  Every parameter, with its default.
hw_bridge:
  ros__parameters:
    backend: 'serial'  # device backend: 'serial' (USB board) or 'sysfs' (Linux counter + PWM)
    autostart: false  # go through configure and activate by itself at start-up
    publish_rate_hz: 200.0  # rate of polling the device and publishing /wdm/encoder, Hz [1, 2000]
    diagnostics_rate_hz: 1.0  # rate of /diagnostics, Hz [0.1, 50]
    serial_port: '/dev/ttyACM0'  # serial device of the board (a udev or emulator symlink is fine)
    serial_baud: 115200  # baud rate (USB CDC boards ignore it) [1200, 4e+06]
    encoder_period_us: 4000  # period of the board encoder stream, us [250, 100000]
    board_failsafe_timeout_s: 0.25  # board (serial) or guard process (sysfs) drives the safe pulse after this long without host frames / servo writes, s [0.02, 10]
    heartbeat_period_s: 0.05  # host heartbeat period to the board, s [0.005, 1]
    link_timeout_s: 0.5  # no frame from the board for this long = link lost, s [0.05, 10]
    reconnect_period_s: 1.0  # retry period for reopening a lost device, s [0.05, 60]
    servo_output: 'backend'  # servo pulses from 'backend' (the board / sysfs PWM) or 'maestro' (a Pololu Maestro, compact protocol)
    maestro_port: '/dev/ttyACM1'  # the Maestro's command port (servo_output 'maestro')
    maestro_channel: 0  # Maestro channel of the servo [0, 23]
    sysfs_root: '/sys'  # root of the sysfs tree (tests point it at an emulated tree)
    counter_device: 'counter0'  # counter device under bus/counter/devices
    counter_count: 'count0'  # count of the pitch encoder in the counter device
    wing_counter_count: ''  # count of the wing encoder in the same device; '' = none
    pwm_chip: 'pwmchip0'  # PWM chip under class/pwm
    pwm_channel: 0  # PWM channel of the servo [0, 1023]
    pwm_frequency_hz: 50.0  # servo frame rate, Hz [20, 400]
    counts_per_rev: 2048  # pitch encoder counts per revolution (x4 decoding) [4, 1.07374e+09]
    encoder_direction: 1  # +1 or -1: sign so that positive angle is nose up [-1, 1]
    zero_offset_counts: 0  # raw count at theta = 0 until zeroed by set_zero or index
    wing_counts_per_rev: 4096  # wing encoder counts per revolution [4, 1.07374e+09]
    wing_direction: 1  # +1 or -1 for the wing encoder [-1, 1]
    wing_zero_offset_counts: 0  # raw wing count at phi = 0
    servo_neutral_us: 1500.0  # pulse width at phi = 0, us [500, 2500]
    servo_us_per_rad: 636.62  # pulse width change per rad of phi, us/rad (negative = reversed) [-5000, 5000]
    servo_min_us: 1000.0  # shortest pulse ever sent, us [500, 2500]
    servo_max_us: 2000.0  # longest pulse ever sent, us [500, 2500]
    phi_min_deg: -45.0  # travel limit: lowest wing incidence commanded, deg [-90, 90]
    phi_max_deg: 45.0  # travel limit: highest wing incidence commanded, deg [-90, 90]
    safe_phi_deg: 0.0  # safe wing incidence (watchdog, e-stop, faults, release), deg [-90, 90]
    phi_slew_limit_deg_s: 400.0  # slew-rate limit of the commanded wing incidence, deg/s [1, 5000]
    command_timeout_s: 0.1  # watchdog: no /wdm/wing_cmd for this long = servo to safe, s [0.01, 5]
    require_zero: true  # refuse closed-loop commands until zeroed (set_zero or index)
    index_zero: false  # zero at the encoder index pulse when the board reports one
    index_angle_deg: 0.0  # pitch angle at the index pulse, deg [-180, 180]
    encoder_stale_s: 0.1  # no new encoder sample for this long = encoder fault, s [0.005, 5]
    max_pitch_rate_deg_s: 1000.0  # a count change faster than this between samples = implausible jump [1, 100000]
    max_frame_errors: 5  # this many CRC/frame/read errors within frame_error_window_s = fault [1, 100000]
    frame_error_window_s: 1.0  # window for max_frame_errors, s [0.01, 60]
    frozen_window_s: 1.0  # frozen-encoder check window, s [0.1, 60]
    frozen_phi_range_deg: 10.0  # output moved this much in the window with no count change = frozen; 0 disables [0, 180]
    safe_hold_s: 0.3  # hold the safe pulse this long before releasing the output, s [0, 5]
