# Feetech servo models as data (see dynamixel.yaml for the fields).
#
# Byte order: STS/SMS firmware is little-endian, SCS big-endian (the SDK's SCS_END; LeRobot
# feetech/tables.py MODEL_PROTOCOL: sts* = 0, scs0009 = 1). Sign-magnitude items carry their sign in
# `sign_bit` (LeRobot STS_SMS_SERIES_ENCODINGS_TABLE; the SCS table has none but Present Load's
# direction bit 10).

families:
  sts_series:
    protocol: feetech-sts
    byte_order: little
    eeprom_end: 40
    sources:
      registers: http://doc.feetech.cn/#/prodinfodownload?srcType=FT-SMS-STS-emanual-229f4476422d4059abfb1cb0 (LeRobot feetech/tables.py STS_SMS_SERIES_CONTROL_TABLE; FTServo_Python sms_sts.py constants)
      error_bits: scservo_sdk protocol_packet_handler.getRxPacketError (1 voltage, 2 angle sensor, 4 overheat, 8 over-current, 32 overload)
    error_bits:
      0x01: input voltage
      0x02: angle sensor
      0x04: overheating
      0x08: over-current
      0x20: overload
    # Baud Rate (6): value -> bps (FTServo SMS_STS.h / SCSCL.h: SMS_STS_1M 0 ... SMS_STS_38400 7)
    baud_rates: {0: 1000000, 1: 500000, 2: 250000, 3: 128000, 4: 115200, 5: 76800, 6: 57600, 7: 38400}
    registers:
      firmware_major: {address: 0, size: 1, access: r}
      firmware_minor: {address: 1, size: 1, access: r}
      model_number: {address: 3, size: 2, access: r}
      id: {address: 5, size: 1, default: 1}
      baud_rate: {address: 6, size: 1, default: 0}
      return_delay_time: {address: 7, size: 1, default: 0}
      status_return_level: {address: 8, size: 1, default: 1}
      min_position_limit: {address: 9, size: 2, default: 0}
      max_position_limit: {address: 11, size: 2, default: 4095}
      # EEPROM setup items (LeRobot feetech/tables.py STS_SMS_SERIES_CONTROL_TABLE; its
      # configure_motors notes P_Coefficient 32 and D_Coefficient 32 as the defaults)
      max_torque_limit: {address: 16, size: 2, default: 1000}
      p_coefficient: {address: 21, size: 1, default: 32}
      d_coefficient: {address: 22, size: 1, default: 32}
      i_coefficient: {address: 23, size: 1}
      homing_offset: {address: 31, size: 2, sign_bit: 11}
      operating_mode: {address: 33, size: 1}
      torque_enable: {address: 40, size: 1}
      acceleration: {address: 41, size: 1}
      goal_position: {address: 42, size: 2, sign_bit: 15}
      goal_time: {address: 44, size: 2}
      goal_speed: {address: 46, size: 2, sign_bit: 15}
      torque_limit: {address: 48, size: 2, default: 1000}
      lock: {address: 55, size: 1}
      # 56..61: the present block (position, speed, load with bit 10 = direction)
      present_position: {address: 56, size: 2, access: r, sign_bit: 15}
      present_speed: {address: 58, size: 2, access: r, sign_bit: 15}
      present_load: {address: 60, size: 2, access: r, sign_bit: 10}
      present_voltage: {address: 62, size: 1, access: r}
      present_temperature: {address: 63, size: 1, access: r}
      status: {address: 65, size: 1, access: r}
      moving: {address: 66, size: 1, access: r}
      present_current: {address: 69, size: 2, access: r}
    emulator:
      speed_register: goal_speed
      speed_unit_ticks_per_s: 1.0
      velocity_register: present_speed

  scs_series:
    protocol: feetech-scs
    byte_order: big
    eeprom_end: 40
    sources:
      registers: http://doc.feetech.cn/#/prodinfodownload?srcType=FT-SCSCL-emanual-cbcc8ab2e3384282a01d4bf3 (LeRobot feetech/tables.py SCS_SERIES_CONTROL_TABLE; rustypot src/servo/feetech/scs0009.rs; FTServo_Python scscl.py)
      error_bits: scservo_sdk protocol_packet_handler.getRxPacketError
    error_bits:
      0x01: input voltage
      0x02: angle sensor
      0x04: overheating
      0x08: over-current
      0x20: overload
    # Baud Rate (6): value -> bps (FTServo SMS_STS.h / SCSCL.h: SMS_STS_1M 0 ... SMS_STS_38400 7)
    baud_rates: {0: 1000000, 1: 500000, 2: 250000, 3: 128000, 4: 115200, 5: 76800, 6: 57600, 7: 38400}
    registers:
      firmware_major: {address: 0, size: 1, access: r}
      firmware_minor: {address: 1, size: 1, access: r}
      model_number: {address: 3, size: 2, access: r}
      id: {address: 5, size: 1, default: 1}
      baud_rate: {address: 6, size: 1, default: 0}
      return_delay_time: {address: 7, size: 1, default: 0}
      status_return_level: {address: 8, size: 1, default: 1}
      min_position_limit: {address: 9, size: 2, default: 0}
      max_position_limit: {address: 11, size: 2, default: 1023}
      # EEPROM setup items, as on STS (LeRobot feetech/tables.py SCS_SERIES_CONTROL_TABLE)
      max_torque_limit: {address: 16, size: 2, default: 1000}
      p_coefficient: {address: 21, size: 1, default: 32}
      d_coefficient: {address: 22, size: 1, default: 32}
      i_coefficient: {address: 23, size: 1}
      torque_enable: {address: 40, size: 1}
      acceleration: {address: 41, size: 1}
      goal_position: {address: 42, size: 2}
      goal_time: {address: 44, size: 2}
      goal_speed: {address: 46, size: 2}
      lock: {address: 48, size: 1}
      # 56..61: the present block (big-endian words)
      present_position: {address: 56, size: 2, access: r}
      present_speed: {address: 58, size: 2, access: r}
      present_load: {address: 60, size: 2, access: r, sign_bit: 10}
      present_voltage: {address: 62, size: 1, access: r}
      present_temperature: {address: 63, size: 1, access: r}
      status: {address: 65, size: 1, access: r}
      moving: {address: 66, size: 1, access: r}
    emulator:
      speed_register: goal_speed
      speed_unit_ticks_per_s: 1.0
      velocity_register: present_speed

notes:
  sts_sync_read: &sts_sync "FTServo_Python's sync read example is tested with ST3215/ST3020/ST3025 (STS protocol); LeRobot FeetechMotorsBus sync-reads STS servos; rustypot sts3215.rs keeps the default supports_sync_read = true"

models:
  sts3215:
    family: sts_series
    model_number: 777
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_load
    load_unit: 0.1 % (bit 10 = direction)
    sync_read: true
    fast_sync_read: false
    sources:
      model_number: LeRobot src/lerobot/motors/feetech/tables.py MODEL_NUMBER_TABLE (sts3215 = 777; the SDK reads it at address 3, little-endian)
      sync_read: *sts_sync
      fast_sync_read: Feetech has no FAST_SYNC_READ instruction (scservo_sdk scservo_def.py)
    emulator:
      max_speed_rpm: 45.0  # 3072 ticks/s, ~45 rpm at 7.4 V
      contact_load: 800
      power_on: {firmware_major: 3, firmware_minor: 6, present_voltage: 74, present_temperature: 30}
  sts3250:
    family: sts_series
    model_number: 2825
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_load
    load_unit: 0.1 % (bit 10 = direction)
    sync_read: true
    fast_sync_read: false
    sources:
      model_number: LeRobot src/lerobot/motors/feetech/tables.py MODEL_NUMBER_TABLE (sts3250 = 2825; STS_SMS_SERIES_CONTROL_TABLE)
      sync_read: *sts_sync
      fast_sync_read: Feetech has no FAST_SYNC_READ instruction (scservo_sdk scservo_def.py)
    emulator:
      max_speed_rpm: 45.0  # approximate, for the emulator only
      contact_load: 800
      power_on: {firmware_major: 3, firmware_minor: 6, present_voltage: 120, present_temperature: 30}
  sts3032:
    family: sts_series
    # No public source found for its model number (not in LeRobot's MODEL_NUMBER_TABLE nor rustypot's
    # sts3032.rs, which gives only the register table). A hand file must give it in `models:` (read it
    # with `graspbridge scan`) before a drive with check_models accepts the servo.
    model_number: null
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_load
    load_unit: 0.1 % (bit 10 = direction)
    sync_read: true
    fast_sync_read: false
    sources:
      model_number: unknown (see the comment above)
      registers: "rustypot src/servo/feetech/sts3032.rs (the STS3215 table: goal 42, present position 56, speed 58, load 60, current 69)"
      sync_read: *sts_sync
      fast_sync_read: Feetech has no FAST_SYNC_READ instruction (scservo_sdk scservo_def.py)
    emulator:
      max_speed_rpm: 45.0  # approximate, for the emulator only
      contact_load: 800
      power_on: {firmware_major: 3, firmware_minor: 6, present_voltage: 60, present_temperature: 30}
  scs0009:
    family: scs_series
    model_number: 1284
    ticks_per_rev: 1228.8   # 1024 ticks span 300 degrees
    tick_range: [0, 1023]
    load_register: present_load
    load_unit: 0.1 % (bit 10 = direction)
    sync_read: false
    fast_sync_read: false
    sources:
      model_number: LeRobot src/lerobot/motors/feetech/tables.py MODEL_NUMBER_TABLE (scs0009 = 1284, big-endian at address 3)
      sync_read: rustypot src/servo/feetech/scs0009.rs declares supports_sync_read = false (the wording quoted in issue 11 was not found in the stored revision); LeRobot FeetechMotorsBus refuses sync_read on the SCS protocol (docs/protocols.md 3.3); the AmazingHand drives its SCS0009s with sync write only (pollen-robotics/AmazingHand PythonExample, rustypot Scs0009PyController)
      fast_sync_read: Feetech has no FAST_SYNC_READ instruction (scservo_sdk scservo_def.py)
    emulator:
      max_speed_rpm: 100.0  # 2048 ticks/s: 0.1 s/60 degrees at 4.8 V
      contact_load: 800
      power_on: {firmware_major: 3, firmware_minor: 6, present_voltage: 50, present_temperature: 30}
