# Dynamixel servo models as data (read by bridge/model_data.py; validated once, errors give file:line).
#
# A family is a control-table layout shared by several models; a model names its family and adds what
# is its own (model number, limits, load unit, emulator facts), and may override or remove (null) a
# family register. Every fact carries the page it comes from in `sources`.
#
# Register fields: address, size (bytes), access (r | rw, default rw), sign (none | twos, or
# sign_bit: N for sign-magnitude / direction-bit items), default (power-on value, default 0).
# Addresses below the family's `eeprom_end` are EEPROM.
#
# sync_read: the firmware answers SYNC_READ (0x82). fast_sync_read: it answers FAST_SYNC_READ (0x8A)
# with one merged status. Where the public evidence is thin the `sources` entry says so, and a bus
# with `sync_read: auto` (the default) probes it once at start instead of trusting it.

families:
  x_series:
    protocol: dynamixel2
    byte_order: little
    eeprom_end: 64
    sources:
      registers: "https://emanual.robotis.com/docs/en/dxl/x/xl330-m288/#control-table (the same addresses on every X-series page cited per model; LeRobot dynamixel/tables.py X_SERIES_CONTROL_TABLE)"
      error_bits: "https://emanual.robotis.com/docs/en/dxl/protocol2/#error (bit 7 = alert)"
      hardware_error_bits: "https://emanual.robotis.com/docs/en/dxl/x/xl330-m288/#hardware-error-status (_includes/en/dxl/control_table_shutdown.md)"
    error_bits: {0x80: "alert (hardware error: read Hardware Error Status)"}
    hardware_error_bits:
      0x01: input voltage
      0x04: overheating
      0x08: motor encoder
      0x10: electrical shock
      0x20: overload
    # Baud Rate (8): value -> bps (e-manual, e.g. /docs/en/dxl/x/xc330-m288/#baud-rate8)
    baud_rates: {0: 9600, 1: 57600, 2: 115200, 3: 1000000, 4: 2000000, 5: 3000000, 6: 4000000, 7: 4500000}
    registers:
      model_number: {address: 0, size: 2, access: r}
      firmware_version: {address: 6, size: 1, access: r}
      id: {address: 7, size: 1, default: 1}
      baud_rate: {address: 8, size: 1, default: 1}
      # values / range / max_from: what the firmware takes; anything else is a Data Range (0x04) or
      # Data Limit (0x06) error (e-manual XL330-M288: Return Delay Time 0~254, Operating Mode 0 current,
      # 1 velocity, 3 position, 4 extended position, 5 current-based position, 16 PWM; gains 0~16,383;
      # Goal Current -Current Limit(38) ~ Current Limit(38))
      return_delay_time: {address: 9, size: 1, default: 250, range: [0, 254]}
      drive_mode: {address: 10, size: 1}
      operating_mode: {address: 11, size: 1, default: 3, values: [0, 1, 3, 4, 5, 16]}
      homing_offset: {address: 20, size: 4, sign: twos}
      current_limit: {address: 38, size: 2}
      velocity_limit: {address: 44, size: 4}
      max_position_limit: {address: 48, size: 4, default: 4095}
      min_position_limit: {address: 52, size: 4, default: 0}
      shutdown: {address: 63, size: 1}
      torque_enable: {address: 64, size: 1}
      led: {address: 65, size: 1}
      status_return_level: {address: 68, size: 1, default: 2}
      hardware_error_status: {address: 70, size: 1, access: r}
      # 80..84 position D/I/P gains (RAM; XL330/XC330 e-manual control table: P 400, I 0, D 0 at
      # power-on) and 102 Goal Current, the current cap in current-based position mode (5); the
      # LEAP Hand API writes exactly these (leap-hand/LEAP_Hand_API python/main.py: 84, 82, 80, 102)
      position_d_gain: {address: 80, size: 2, range: [0, 16383]}
      position_i_gain: {address: 82, size: 2, range: [0, 16383]}
      position_p_gain: {address: 84, size: 2, default: 400, range: [0, 16383]}
      goal_current: {address: 102, size: 2, sign: twos, max_from: current_limit}
      profile_acceleration: {address: 108, size: 4}
      profile_velocity: {address: 112, size: 4}
      goal_position: {address: 116, size: 4, sign: twos}
      moving: {address: 122, size: 1, access: r}
      # 126..135 is the present block the drive reads each cycle (bridge/buses/present.py)
      present_current: {address: 126, size: 2, access: r, sign: twos}
      present_velocity: {address: 128, size: 4, access: r, sign: twos}
      present_position: {address: 132, size: 4, access: r, sign: twos}
      present_input_voltage: {address: 144, size: 2, access: r}
      present_temperature: {address: 146, size: 1, access: r}
    emulator:
      speed_register: profile_velocity
      speed_unit_rpm: 0.229
      speed_limit_register: velocity_limit
      velocity_register: present_velocity

  # XL430 / XC430 / MX-28(2.0): the X-series layout without current sensing: Present Load (0.1 %) at
  # 126 where the others have Present Current, and no Current Limit (38).
  x_series_load:
    base: x_series
    sources:
      registers: "https://emanual.robotis.com/docs/en/dxl/x/xl430-w250/#control-table (Present Load 126, 0.1 %, -1000..1000; no Current Limit)"
    registers:
      # no current sensing: no current modes (e-manual XL430-W250 Operating Mode: 1, 3, 4, 16)
      operating_mode: {address: 11, size: 1, default: 3, values: [1, 3, 4, 16]}
      current_limit: null
      goal_current: null
      present_current: null
      present_load: {address: 126, size: 2, access: r, sign: twos}

  xl320:
    protocol: dynamixel2
    byte_order: little
    eeprom_end: 24
    sources:
      registers: "https://emanual.robotis.com/docs/en/dxl/x/xl320/#control-table (rustypot src/servo/dynamixel/xl320.rs agrees)"
      error_bits: "https://emanual.robotis.com/docs/en/dxl/protocol2/#error"
      hardware_error_bits: "https://emanual.robotis.com/docs/en/dxl/x/xl320/#shutdown (bit 0 overload, bit 1 overheating, bit 2 input voltage)"
    error_bits: {0x80: "alert (hardware error: read Hardware Error Status)"}
    hardware_error_bits:
      0x01: overload
      0x02: overheating
      0x04: input voltage
    baud_rates: {0: 9600, 1: 57600, 2: 115200, 3: 1000000}   # e-manual xl320 #baud-rate
    registers:
      model_number: {address: 0, size: 2, access: r}
      firmware_version: {address: 2, size: 1, access: r}
      id: {address: 3, size: 1, default: 1}
      baud_rate: {address: 4, size: 1, default: 3}
      return_delay_time: {address: 5, size: 1, default: 250}
      min_position_limit: {address: 6, size: 2, default: 0}
      max_position_limit: {address: 8, size: 2, default: 1023}
      control_mode: {address: 11, size: 1, default: 2}
      status_return_level: {address: 17, size: 1, default: 2}
      shutdown: {address: 18, size: 1, default: 3}
      torque_enable: {address: 24, size: 1}
      led: {address: 25, size: 1}
      goal_position: {address: 30, size: 2}
      moving_speed: {address: 32, size: 2}
      torque_limit: {address: 35, size: 2, default: 1023}
      # 37..42: the present block (position, speed, load)
      present_position: {address: 37, size: 2, access: r}
      present_speed: {address: 39, size: 2, access: r, sign_bit: 10}
      present_load: {address: 41, size: 2, access: r, sign_bit: 10}
      present_voltage: {address: 45, size: 1, access: r}
      present_temperature: {address: 46, size: 1, access: r}
      moving: {address: 49, size: 1, access: r}
      hardware_error_status: {address: 50, size: 1, access: r}
    emulator:
      speed_register: moving_speed
      speed_unit_rpm: 0.111
      velocity_register: present_speed

  ax_series:
    protocol: dynamixel1
    byte_order: little
    eeprom_end: 24
    sources:
      registers: "https://emanual.robotis.com/docs/en/dxl/ax/ax-12a/#control-table (AX-18A has the same table, https://emanual.robotis.com/docs/en/dxl/ax/ax-18a/#control-table)"
      error_bits: "https://emanual.robotis.com/docs/en/dxl/protocol1/#status-packetreturn-packet"
    error_bits:
      0x01: input voltage
      0x02: angle limit
      0x04: overheating
      0x08: range
      0x10: checksum
      0x20: overload
      0x40: instruction
    # Baud Rate (4): bps = 2,000,000 / (value + 1); the e-manual's table of values (ax-12a #baud-rate)
    baud_rates: {1: 1000000, 3: 500000, 4: 400000, 7: 250000, 9: 200000, 16: 115200, 34: 57600, 103: 19200, 207: 9600}
    registers:
      model_number: {address: 0, size: 2, access: r}
      firmware_version: {address: 2, size: 1, access: r}
      id: {address: 3, size: 1, default: 1}
      baud_rate: {address: 4, size: 1, default: 1}
      return_delay_time: {address: 5, size: 1, default: 250}
      min_position_limit: {address: 6, size: 2, default: 0}      # CW angle limit
      max_position_limit: {address: 8, size: 2, default: 1023}   # CCW angle limit
      status_return_level: {address: 16, size: 1, default: 2}
      torque_enable: {address: 24, size: 1}
      led: {address: 25, size: 1}
      goal_position: {address: 30, size: 2}
      moving_speed: {address: 32, size: 2}
      torque_limit: {address: 34, size: 2, default: 1023}
      # 36..41: the present block (position, speed, load with bit 10 = direction)
      present_position: {address: 36, size: 2, access: r}
      present_speed: {address: 38, size: 2, access: r, sign_bit: 10}
      present_load: {address: 40, size: 2, access: r, sign_bit: 10}
      present_voltage: {address: 42, size: 1, access: r}
      present_temperature: {address: 43, size: 1, access: r}
      moving: {address: 46, size: 1, access: r}
      lock: {address: 47, size: 1}
    emulator:
      speed_register: moving_speed
      speed_unit_rpm: 0.111
      velocity_register: present_speed

# Fast Sync Read on X series: the instruction is in DYNAMIXEL SDK 3.8.1+/4.x (GroupSyncRead.fastSyncRead,
# installed dynamixel_sdk 4.1.0 robotis_def.INST_FAST_SYNC_READ = 0x8A) and ROBOTIS'
# dynamixel_hardware_interface 1.3.0 reads X-series servos with GroupFastSyncRead (CHANGELOG.rst). The
# e-manual revision searched here (ROBOTIS-GIT/emanual docs/en/dxl/protocol2.md) does not list it nor
# the firmware that first answers it (a third-party note says XL330 firmware v46+). So the claim is
# firmware-dependent: `sync_read: auto` probes it at start and falls back to SYNC_READ.
notes:
  fast_sync_x: &fast_x "X-series firmware (see the note above notes.fast_sync_x in this file); probed at start under sync_read: auto"

models:
  xl330-m077:
    family: x_series
    model_number: 1190
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 1 mA
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/x/xl330-m077/#control-table-of-eeprom-area (1,190; Current Limit 1,750 x 1 mA; Velocity Limit 1,620; Shutdown 53)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 370.98   # Velocity Limit 1,620 x 0.229 rpm
      contact_load: 900
      power_on: {firmware_version: 46, velocity_limit: 1620, current_limit: 1750, shutdown: 53, present_input_voltage: 50, present_temperature: 30}
  xl330-m288:
    family: x_series
    model_number: 1200
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 1 mA
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/x/xl330-m288/#control-table-of-eeprom-area (1,200; Current Limit 1,750; Velocity Limit 445; Shutdown 53)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 101.905  # Velocity Limit 445 x 0.229 rpm
      contact_load: 900
      power_on: {firmware_version: 46, velocity_limit: 445, current_limit: 1750, shutdown: 53, present_input_voltage: 50, present_temperature: 30}
  xc330-m181:
    family: x_series
    model_number: 1230
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 1 mA
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/x/xc330-m181/#control-table-of-eeprom-area (1,230; Current Limit 2,352; Velocity Limit 545; Shutdown 52)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 124.805  # 545 x 0.229
      contact_load: 900
      power_on: {firmware_version: 46, velocity_limit: 545, current_limit: 2352, shutdown: 52, present_input_voltage: 50, present_temperature: 30}
  xc330-m288:
    family: x_series
    model_number: 1240
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 1 mA
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/x/xc330-m288/#control-table-of-eeprom-area (1,240; Current Limit 2,352; Velocity Limit 350; Shutdown 52)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 80.15  # 350 x 0.229
      contact_load: 900
      power_on: {firmware_version: 46, velocity_limit: 350, current_limit: 2352, shutdown: 52, present_input_voltage: 50, present_temperature: 30}
  xc330-t181:
    family: x_series
    model_number: 1210
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 1 mA
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/x/xc330-t181/#control-table-of-eeprom-area (1,210; Current Limit 910; Velocity Limit 510; Shutdown 52)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 116.79  # 510 x 0.229
      contact_load: 500
      power_on: {firmware_version: 46, velocity_limit: 510, current_limit: 910, shutdown: 52, present_input_voltage: 120, present_temperature: 30}
  xc330-t288:
    family: x_series
    model_number: 1220
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 1 mA
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/x/xc330-t288/#control-table-of-eeprom-area (1,220; Current Limit 910; Velocity Limit 320; Shutdown 52)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 73.28  # 320 x 0.229
      contact_load: 500
      power_on: {firmware_version: 46, velocity_limit: 320, current_limit: 910, shutdown: 52, present_input_voltage: 120, present_temperature: 30}
  xl430-w250:
    family: x_series_load
    model_number: 1060
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_load
    load_unit: 0.1 %
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/x/xl430-w250/#control-table-of-eeprom-area (1,060; Velocity Limit 265; Shutdown 52; Present Load 126 in 0.1 %)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 60.685  # 265 x 0.229
      contact_load: 800
      power_on: {firmware_version: 46, velocity_limit: 265, shutdown: 52, present_input_voltage: 120, present_temperature: 30}
  xc430-w150:
    family: x_series_load
    model_number: 1070
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_load
    load_unit: 0.1 %
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: ROBOTIS-GIT/Dynamixel2Arduino src/actuator.h (XC430_W150 = 1070; LeRobot dynamixel/tables.py MODEL_NUMBER_TABLE agrees); table https://emanual.robotis.com/docs/en/dxl/x/xc430-w150/#control-table (XL430 layout)
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 60.0  # approximate, for the emulator only
      contact_load: 800
      power_on: {firmware_version: 46, shutdown: 52, present_input_voltage: 120, present_temperature: 30}  # Shutdown as on the other X pages
  xc430-w240:
    family: x_series_load
    model_number: 1080
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_load
    load_unit: 0.1 %
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: ROBOTIS-GIT/Dynamixel2Arduino src/actuator.h (XC430_W240 = 1080); table https://emanual.robotis.com/docs/en/dxl/x/xc430-w240/#control-table (XL430 layout)
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 60.0  # approximate, for the emulator only
      contact_load: 800
      power_on: {firmware_version: 46, shutdown: 52, present_input_voltage: 120, present_temperature: 30}
  xm430-w210:
    family: x_series
    model_number: 1030
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 2.69 mA
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: ROBOTIS-GIT/Dynamixel2Arduino src/actuator.h (XM430_W210 = 1030); table https://emanual.robotis.com/docs/en/dxl/x/xm430-w210/#control-table (the XM430-W350 layout, current in 2.69 mA)
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 80.0  # approximate, for the emulator only
      contact_load: 500
      power_on: {firmware_version: 46, shutdown: 52, present_input_voltage: 120, present_temperature: 30}  # Shutdown as on the other X pages
  xm430-w350:
    family: x_series
    model_number: 1020
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 2.69 mA
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/#control-table-of-eeprom-area (1,020; Current Limit 1,193 x 2.69 mA; Velocity Limit 350; Shutdown 52)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 80.15  # 350 x 0.229
      contact_load: 500
      power_on: {firmware_version: 46, velocity_limit: 350, current_limit: 1193, shutdown: 52, present_input_voltage: 120, present_temperature: 30}
  xm540-w150:
    family: x_series
    model_number: 1130
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 2.69 mA
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: ROBOTIS-GIT/Dynamixel2Arduino src/actuator.h (XM540_W150 = 1130); table https://emanual.robotis.com/docs/en/dxl/x/xm540-w150/#control-table (the XM540-W270 layout)
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 50.0  # approximate, for the emulator only
      contact_load: 500
      power_on: {firmware_version: 46, shutdown: 52, present_input_voltage: 120, present_temperature: 30}  # Shutdown as on the other X pages
  xm540-w270:
    family: x_series
    model_number: 1120
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 2.69 mA
    sync_read: true
    fast_sync_read: true
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/x/xm540-w270/#control-table-of-eeprom-area (1,120; Current Limit 2,047 x 2.69 mA; Velocity Limit 128; Shutdown 52)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: *fast_x
    emulator:
      max_speed_rpm: 29.312  # 128 x 0.229
      contact_load: 500
      power_on: {firmware_version: 46, velocity_limit: 128, current_limit: 2047, shutdown: 52, present_input_voltage: 120, present_temperature: 30}
  mx-28-2:
    family: x_series_load
    model_number: 30
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_load
    load_unit: 0.1 %
    sync_read: true
    fast_sync_read: false
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/mx/mx-28-2/#control-table-of-eeprom-area (30; Velocity Limit 380; Shutdown 52; Present Load 126; no Current Limit)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: no public evidence found that MX(2.0) firmware answers 0x8A; plain SYNC_READ
    emulator:
      max_speed_rpm: 87.02  # Velocity Limit 380 x 0.229
      contact_load: 800
      power_on: {firmware_version: 46, velocity_limit: 380, shutdown: 52, present_input_voltage: 120, present_temperature: 30}
  mx-64-2:
    family: x_series
    model_number: 311
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 3.36 mA
    sync_read: true
    fast_sync_read: false
    sources:
      model_number: ROBOTIS-GIT/Dynamixel2Arduino src/actuator.h (MX64_2 = 311; current 3.36 mA per unit in its dependency_mx64_2 table); table https://emanual.robotis.com/docs/en/dxl/mx/mx-64-2/#control-table
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: no public evidence found that MX(2.0) firmware answers 0x8A; plain SYNC_READ
    emulator:
      max_speed_rpm: 63.0  # approximate, for the emulator only
      contact_load: 500
      power_on: {firmware_version: 46, shutdown: 52, present_input_voltage: 120, present_temperature: 30}
  mx-106-2:
    family: x_series
    model_number: 321
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 3.36 mA
    sync_read: true
    fast_sync_read: false
    sources:
      model_number: ROBOTIS-GIT/Dynamixel2Arduino src/actuator.h (MX106_2 = 321); table https://emanual.robotis.com/docs/en/dxl/mx/mx-106-2/#control-table
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol2/#sync-read"
      fast_sync_read: no public evidence found that MX(2.0) firmware answers 0x8A; plain SYNC_READ
    emulator:
      max_speed_rpm: 55.0  # approximate, for the emulator only
      contact_load: 500
      power_on: {firmware_version: 46, shutdown: 52, present_input_voltage: 120, present_temperature: 30}
  xl-320:
    family: xl320
    model_number: 350
    ticks_per_rev: 1228.8   # 1024 ticks span 300 degrees
    tick_range: [0, 1023]
    load_register: present_load
    load_unit: 0.1 % (bit 10 = direction)
    sync_read: true
    fast_sync_read: false
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/x/xl320/#control-table-of-eeprom-area (350; resolution 0.29 degrees)"
      sync_read: rustypot src/servo/dynamixel/xl320.rs reads position..load of XL-320s with sync_read (Protocol 2.0)
      fast_sync_read: no public evidence found that XL-320 firmware answers 0x8A; plain SYNC_READ
    emulator:
      max_speed_rpm: 114.0  # e-manual: no-load speed 114 rpm at 7.4 V
      contact_load: 800
      power_on: {firmware_version: 24, present_voltage: 74, present_temperature: 30}
  ax-12a:
    family: ax_series
    model_number: 12
    ticks_per_rev: 1228.8   # 1024 ticks span 300 degrees
    tick_range: [0, 1023]
    load_register: present_load
    load_unit: 0.1 % (bit 10 = direction)
    sync_read: false
    fast_sync_read: false
    sources:
      model_number: "https://emanual.robotis.com/docs/en/dxl/ax/ax-12a/#control-table (12)"
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol1/ (Protocol 1.0 has no SYNC_READ; dynamixel_sdk GroupSyncRead answers COMM_NOT_AVAILABLE under 1.0)"
      fast_sync_read: Protocol 1.0
    emulator:
      max_speed_rpm: 51.0  # ~51 rpm at 12 V
      contact_load: 800
      power_on: {firmware_version: 24, present_voltage: 120, present_temperature: 30}
  ax-18a:
    family: ax_series
    model_number: 18
    ticks_per_rev: 1228.8
    tick_range: [0, 1023]
    load_register: present_load
    load_unit: 0.1 % (bit 10 = direction)
    sync_read: false
    fast_sync_read: false
    sources:
      model_number: ROBOTIS-GIT/Dynamixel2Arduino src/actuator.h (AX18A = 18); table https://emanual.robotis.com/docs/en/dxl/ax/ax-18a/#control-table
      sync_read: "https://emanual.robotis.com/docs/en/dxl/protocol1/ (Protocol 1.0 has no SYNC_READ)"
      fast_sync_read: Protocol 1.0
    emulator:
      max_speed_rpm: 97.0  # approximate, for the emulator only
      contact_load: 800
      power_on: {firmware_version: 24, present_voltage: 120, present_temperature: 30}
