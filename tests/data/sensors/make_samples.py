"""Write the synthetic sample logs of this folder (run once; the files are committed).

Every sample carries the same known signal, so the tests can check values:
lateral acceleration a(t) = 0.8 sin(2 pi 1.3 t) [m s^-2] on the axis each
format puts laterally by default, 0.3 [m s^-2] longitudinally and g
vertically, plus seeded noise. See README.md.
"""

from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
G = 9.80665
RATE = 100.0
N = 40


def signal(t):
    return 0.8 * np.sin(2 * np.pi * 1.3 * t)


def phyphox_rows(rng):
    t = np.arange(N) / RATE + 0.0107 + rng.normal(0, 2e-5, N)  # phyphox starts a few ms in, with jitter
    lat = signal(t)
    x = -lat  # phone flat, top forward: x points right
    y = np.full(N, 0.3) + rng.normal(0, 0.01, N)
    z = np.full(N, G) + rng.normal(0, 0.01, N)
    return t, x, y, z


def sci(v):
    return f"{v:.9E}".replace("E+0", "E").replace("E-0", "E-").replace("E+", "E")


def write_phyphox(rng):
    t, x, y, z = phyphox_rows(rng)
    names = ["Time (s)", "Acceleration x (m/s^2)", "Acceleration y (m/s^2)", "Acceleration z (m/s^2)",
             "Absolute acceleration (m/s^2)"]
    absolute = np.sqrt(x**2 + y**2 + z**2)
    variants = {"comma_point": (",", "."), "tab_point": ("\t", "."), "semicolon_point": (";", "."),
                "tab_comma": ("\t", ","), "semicolon_comma": (";", ",")}
    for key, (delim, dec) in variants.items():
        lines = [delim.join(f'"{n}"' for n in names)]
        for row in zip(t, x, y, z, absolute):
            lines.append(delim.join(sci(v).replace(".", dec) for v in row))
        (HERE / f"phyphox_{key}.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    german = ["Zeit (s)", "Lineare Beschleunigung x (m/s^2)", "Lineare Beschleunigung y (m/s^2)",
              "Lineare Beschleunigung z (m/s^2)"]
    lines = [";".join(f'"{n}"' for n in german)]
    for row in zip(t, x, y, z - G):
        lines.append(";".join(sci(v).replace(".", ",") for v in row))
    (HERE / "phyphox_german_linear.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_sensorlogger(rng):
    t = np.arange(N) / RATE - 0.03  # three samples buffered before the recording started
    t0_ns = 1_714_566_000_123_456_789
    ns = t0_ns + np.round(t * 1e9).astype(np.int64) + rng.integers(-20_000, 20_000, N)
    lat = signal((ns - ns[0]) * 1e-9)
    lines = ["time,seconds_elapsed,z,y,x"]
    for k in range(N):
        lines.append(f"{ns[k]},{t[k]:.6f},{G + rng.normal(0, 0.01):.6f},{0.3 + rng.normal(0, 0.01):.6f},"
                     f"{-lat[k]:.6f}")
    (HERE / "sensorlogger_Accelerometer.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_matlab(rng):
    lines = ["Timestamp,X,Y,Z"]
    for k in range(N):
        t = k / 50.0
        ms = 123 + k * 20
        s, ms = 5 + ms // 1000, ms % 1000
        lines.append(f"11-Mar-2024 14:23:{s:02d}.{ms:03d},{-signal(t):.4f},{0.3 + rng.normal(0, 0.01):.4f},"
                     f"{G + rng.normal(0, 0.01):.4f}")
    (HERE / "matlab_Acceleration.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


XSENS_HEADER = """// General information:
//  MT Manager version: 2022.2.0
//  XDA version: 2022.2.0 build 7381 rev 124627 built on 2023-07-19
// Device information:
//  DeviceId: 00B42D4F
//  ProductCode: MTW2-3A7G6
//  Firmware Version: 4.4.0
//  Hardware Version: 1.1.0
// Device settings:
//  Filter Profile: human(46.1)
//  Update Rate: 100.0Hz
//  Option Flags: Orientation Smoother Disabled, Position/Velocity Smoother Disabled
// Coordinate system: ENU"""


def write_xsens(rng):
    cols = ["PacketCounter", "SampleTimeFine", "UTC_Nano", "UTC_Year", "UTC_Month", "UTC_Day", "UTC_Hour",
            "UTC_Minute", "UTC_Second", "UTC_Valid", "Acc_X", "Acc_Y", "Acc_Z", "Gyr_X", "Gyr_Y", "Gyr_Z"]
    for name, utc in (("xsens_mtw_nan_utc.txt", False), ("xsens_mti_utc.txt", True)):
        lines = [XSENS_HEADER, "\t".join(cols)]
        stf0 = 4_294_965_000  # SampleTimeFine rolls over at 2^32 in this log
        for k in range(N):
            t = k / RATE
            stf = (stf0 + k * 100) % (1 << 32)
            if utc:
                ns = 250_000_000 + k * 10_000_000
                sec, nano = 12 + ns // 1_000_000_000, ns % 1_000_000_000
                utc_cells = [str(nano), "2024", "5", "1", "9", "30", str(sec), "7"]
            else:
                utc_cells = ["NaN"] * 8
            cells = [str(65530 + k if k < 6 else k - 6), str(stf), *utc_cells,  # PacketCounter wraps at 2^16
                     f"{0.3 + rng.normal(0, 0.01):.6f}", f"{signal(t):.6f}", f"{G + rng.normal(0, 0.01):.6f}",
                     f"{rng.normal(0, 0.002):.6f}", f"{rng.normal(0, 0.002):.6f}", f"{0.05:.6f}"]
            lines.append("\t".join(cells))
        (HERE / name).write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_shimmer(rng):
    dev = "Shimmer_40AC"
    names = [f"{dev}_Timestamp_Unix_CAL", f"{dev}_Accel_LN_X_CAL", f"{dev}_Accel_LN_Y_CAL",
             f"{dev}_Accel_LN_Z_CAL", f"{dev}_Accel_WR_X_CAL", f"{dev}_Accel_WR_Y_CAL", f"{dev}_Accel_WR_Z_CAL",
             f"{dev}_Battery_CAL", f"{dev}_Gyro_X_CAL", f"{dev}_Gyro_Y_CAL", f"{dev}_Gyro_Z_CAL"]
    units = ["ms", "m/(s^2)", "m/(s^2)", "m/(s^2)", "m/(s^2)", "m/(s^2)", "m/(s^2)", "mV", "deg/s", "deg/s",
             "deg/s"]
    lines = ['"sep=;"', ";".join(names) + ";", ";".join(units) + ";"]
    t0 = 1_595_933_810_034
    for k in range(N):
        ms = t0 + int(np.floor(k * 1000 / 51.2))  # 51.2 Hz written in whole ms
        if k in (10, 25):
            ms = t0 + int(np.floor((k - 1) * 1000 / 51.2))  # the logger repeats a timestamp
        t = (ms - t0) / 1000
        acc = [0.3 + rng.normal(0, 0.01), signal(t), G + rng.normal(0, 0.01)]
        wr = [a + rng.normal(0, 0.05) for a in acc]
        gyro = [rng.normal(0, 0.2), rng.normal(0, 0.2), 2.5]
        cells = [f"{ms / 1e12:.12f}".rstrip("0") + "E12"] + [repr(float(v)) for v in acc + wr] + [
            repr(4139.19 + rng.normal(0, 1))] + [repr(float(v)) for v in gyro]
        lines.append(";".join(cells) + ";")
    (HERE / "shimmer_consensys.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_arduino(rng):
    lines = ["# logger: esp32-imu v0.3 (MPU6050, +-4 g)", "# rate: 100 Hz", "# started: 2024-05-01 09:30",
             "millis,ax (g),ay (g),az (g),gx (deg/s),gy (deg/s),gz (deg/s)"]
    for k in range(N):
        ms = 10 * k + int(rng.integers(0, 2))
        t = ms / 1000
        lines.append(f"{ms},{0.3 / G + rng.normal(0, 0.001):.4f},{signal(t) / G:.4f},{1 + rng.normal(0, 0.001):.4f},"
                     f"{rng.normal(0, 0.1):.2f},{rng.normal(0, 0.1):.2f},{2.86:.2f}")
    lines.append("400,0.0301,0.01")  # the power went off while this line was written
    (HERE / "arduino_esp32_g.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")

    lines = ["# MPU6050 on an Uno, no RTC", "# sample_rate = 50 Hz", "ax_ms2,ay_ms2,az_ms2"]
    for k in range(N):
        t = k / 50
        lines.append(f"{0.3 + rng.normal(0, 0.01):.3f},{signal(t):.3f},{G + rng.normal(0, 0.01):.3f}")
    (HERE / "arduino_no_clock.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_mapping(rng):
    lines = ["Messprotokoll Futtermischwagen", "Geraet: FM-Logger 2", "Zeit;BeschlQuer;BeschlLaengs;BeschlHoch;"
             "Schnecke;Geschw"]
    for k in range(N):
        t = k / 20
        stamp = f"01.05.2024 09:30:{int(t):02d},{int(round((t % 1) * 1000)):03d}"
        cells = [stamp, f"{signal(t) / G:.5f}", f"{0.3 / G:.5f}", f"{1 + rng.normal(0, 0.001):.5f}", "30,0",
                 f"{7.2 + rng.normal(0, 0.05):.2f}"]
        lines.append(";".join(c if c == stamp else c.replace(".", ",") for c in cells))
    (HERE / "mapped_mixer_logger.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_can():
    gvret = ["Time Stamp,ID,Extended,Dir,Bus,LEN,D1,D2,D3,D4,D5,D6,D7,D8"]
    for k in range(20):
        gvret.append(f"{4481122 + k * 10000},00000215,false,Rx,0,8,27,60,{k:02X},60,27,60,27,60,")
    (HERE / "can_gvret.csv").write_text("\n".join(gvret) + "\n", encoding="utf-8")
    edge = ["TimestampEpoch;BusChannel;ID;IDE;DLC;DataLength;Dir;EDL;BRS;ESI;RTR;DataBytes"]
    for k in range(20):
        edge.append(f"{1689951599.925001 + k * 0.01:.6f};1;067;0;8;8;0;0;0;0;0;E19462F0C9F66E{k:02X}")
    (HERE / "can_canedge.csv").write_text("\n".join(edge) + "\n", encoding="utf-8")


# ---- layouts added for issue 15 (own seed, so the files above stay as they were) -------------------------

SL_METADATA = ("version,device name,recording epoch time,recording time,recording timezone,platform,appVersion,"
               "device id,sensors,sampleRateMs,standardisation,platform version")


def write_sensorlogger_ios(rng):
    """A Sensor Logger recording made on an iPhone without "Standardise Units & Frames": every acceleration
    axis is the negative of Android's (x_ios = -x_android = +lateral), uncalibrated acceleration in g."""
    folder = HERE / "sensorlogger_ios"
    folder.mkdir(exist_ok=True)
    t0_ns = 1_714_566_000_000_000_000
    ns = t0_ns + np.arange(N) * 10_000_000 + rng.integers(-20_000, 20_000, N)
    t = (ns - ns[0]) * 1e-9
    lat = signal(t)
    acc = ["time,seconds_elapsed,z,y,x"]
    raw = ["time,seconds_elapsed,z,y,x"]
    for k in range(N):
        # Accelerometer.csv on iOS: user acceleration without gravity, iOS signs (Android x is -lateral)
        acc.append(f"{ns[k]},{t[k]:.6f},{rng.normal(0, 0.01):.6f},{-0.3 + rng.normal(0, 0.01):.6f},{lat[k]:.6f}")
        # AccelerometerUncalibrated.csv on iOS: in g, with gravity; lying flat the iPhone reads z = -1 g
        raw.append(f"{ns[k]},{t[k]:.6f},{-1 + rng.normal(0, 0.001):.6f},{-0.3 / G:.6f},{lat[k] / G:.6f}")
    (folder / "Accelerometer.csv").write_text("\n".join(acc) + "\n", encoding="utf-8")
    (folder / "AccelerometerUncalibrated.csv").write_text("\n".join(raw) + "\n", encoding="utf-8")
    meta = (f"{SL_METADATA}\n3,iPhone 13,{t0_ns // 1_000_000},2024-05-01_12-20-00,Europe/Berlin,ios,1.36.0,"
            "0000-example,Accelerometer|AccelerometerUncalibrated,10|10,false,17.4\n")
    (folder / "Metadata.csv").write_text(meta, encoding="utf-8")


def write_phyphox_custom(rng):
    """A phyphox export of a custom experiment: unquoted labels with units, phyphox's number format."""
    t, x, y, z = phyphox_rows(rng)
    lines = ["Time (s),Accel_X (m/s^2),Accel_Y (m/s^2),Accel_Z (m/s^2)"]
    lines += [",".join(sci(v) for v in row) for row in zip(t, x, y, z)]
    (HERE / "phyphox_custom_labels.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_matlab_struct(rng):
    """MATLAB Mobile data written with writetable of the log's struct: the time column names the sensor."""
    lines = ["Acceleration_Timestamp,X,Y,Z"]
    for k in range(N):
        t = k / 50.0
        ms = 123 + k * 20
        s, ms = 5 + ms // 1000, ms % 1000
        lines.append(f"11-Mar-2024 14:23:{s:02d}.{ms:03d},{-signal(t):.4f},{0.3 + rng.normal(0, 0.01):.4f},"
                     f"{G + rng.normal(0, 0.01):.4f}")
    (HERE / "matlab_struct_log.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_shimmer_four_rows(rng):
    """A Shimmer CSV whose header is four rows: device, signal names, CAL/RAW, units."""
    dev = "Shimmer_9A4E"
    names = ["Timestamp_Unix", "Accel_LN_X", "Accel_LN_Y", "Accel_LN_Z", "Gyro_X", "Gyro_Y", "Gyro_Z"]
    units = ["ms", "m/(s^2)", "m/(s^2)", "m/(s^2)", "deg/s", "deg/s", "deg/s"]
    lines = ['"sep=,"', ",".join([dev] * len(names)), ",".join(names), ",".join(["CAL"] * len(names)),
             ",".join(units)]
    t0 = 1_595_933_810_034
    for k in range(N):
        ms = t0 + k * 20
        t = (ms - t0) / 1000
        cells = [f"{ms:.1f}", f"{0.3 + rng.normal(0, 0.01):.5f}", f"{signal(t):.5f}", f"{G + rng.normal(0, 0.01):.5f}",
                 f"{rng.normal(0, 0.2):.4f}", f"{rng.normal(0, 0.2):.4f}", "2.5"]
        lines.append(",".join(cells))
    (HERE / "shimmer_four_row_header.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_descriptive_loggers(rng):
    """Home-made loggers with descriptive headers, units in brackets, suffixes, or only in a comment line."""
    lines = ["# Feed mixer vibration logger, firmware 1.2", "# board mounted x forward, y left, z up",
             "elapsed (ms),Accel X [g],Accel Y [g],Accel Z [g],Gyro Z [deg/s],Temp [C]"]
    for k in range(N):
        ms = 10 * k
        t = ms / 1000
        lines.append(f"{ms},{0.3 / G:.5f},{signal(t) / G:.5f},{1 + rng.normal(0, 0.001):.5f},2.86,21.5")
    (HERE / "logger_descriptive_header.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")

    lines = ["time_s,acceleration_x_mps2,acceleration_y_mps2,acceleration_z_mps2"]
    for k in range(N):
        t = k / 100
        lines.append(f"{t:.3f},{0.3 + rng.normal(0, 0.01):.4f},{signal(t):.4f},{G + rng.normal(0, 0.01):.4f}")
    (HERE / "logger_suffix_units.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")

    lines = ["# exported by a motion-logging script (CoreMotion)", "# userAcceleration in g, rotationRate in rad/s",
             "timestamp,userAcceleration.x,userAcceleration.y,userAcceleration.z,rotationRate.z,gravity.x"]
    for k in range(N):
        t = 1_714_566_000 + k / 100
        lines.append(f"{t:.3f},{0.3 / G:.5f},{signal(k / 100) / G:.5f},{rng.normal(0, 0.001):.5f},0.05,0.0")
    (HERE / "logger_units_in_comment.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_picoquake(rng):
    """PLab PicoQuake acquisition: five # lines, count (one sample skipped), a_* in g, g_* in deg/s.

    The first three rows carry the gyroscope's full-scale value, as the maker's own sample file does
    while the sensor starts up (clipped). 100 Hz, 40 counts, count 20 missing (so 39 rows).
    """
    lines = ["# PLab PicoQuake Data",
             "# Time: 2024-05-01 09:30:00.125000, Device: 7F3A (E6614103E7654321), FW: 1.0.0",
             "# Num. samples: 39, Duration: 0.39 s",
             "# Config: data_rate = 100.0 Hz, filter = 42 Hz, acc_range = 4 g, gyro_range = 250.0 dps",
             "# Integrity: False, Skipped samples: 1",
             "count,a_x,a_y,a_z,g_x,g_y,g_z"]
    for k in range(N):
        if k == 20:
            continue
        t = k / RATE
        gyro = "-249.99998474121094,-249.99998474121094,-249.99998474121094" if k < 3 else \
            f"{rng.normal(0, 0.2)!r},{rng.normal(0, 0.2)!r},{2.5 + rng.normal(0, 0.2)!r}"
        lines.append(f"{k},{0.3 / G + rng.normal(0, 1e-4)!r},{float(signal(t) / G)!r},{1 + rng.normal(0, 1e-4)!r},{gyro}")
    (HERE / "picoquake_acquisition.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_physicstoolbox(rng):
    """Physics Toolbox Sensor Suite: the g-force meter (g, seconds from the start), and a multi record.

    The multi record has the app's time of day with milliseconds after a colon (23:59:59:990 onwards, so
    the clock passes midnight), the g-force meter and the linear accelerometer on the same rows and the
    gyroscope on rows of its own, 2 ms after each.
    """
    lines = ["time,gFx,gFy,gFz,TgF"]
    for k in range(N):
        t = k / RATE + 0.003
        gx, gy, gz = -signal(t) / G, 0.3 / G + rng.normal(0, 1e-4), 1 + rng.normal(0, 1e-4)
        lines.append(f"{t:.3f},{gx:.5f},{gy:.5f},{gz:.5f},{np.sqrt(gx * gx + gy * gy + gz * gz):.5f}")
    (HERE / "physicstoolbox_gforce.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")

    lines = ["time,gFx,gFy,gFz,TgF,ax,ay,az,aT,wx,wy,wz,wT"]
    start = 23 * 3600 + 59 * 60 + 59.99
    for k in range(N):
        for extra, row in ((0.0, "acc"), (0.002, "gyro")):
            s = (start + k / RATE + extra) % 86400
            hh, mm, ss = int(s // 3600), int(s % 3600 // 60), s % 60
            clock = f"{hh:02d}:{mm:02d}:{int(ss):02d}:{int(round((ss % 1) * 1000)) % 1000:03d}"
            t = k / RATE
            if row == "acc":
                lat = signal(t)
                lines.append(f"{clock},{-lat / G:.5f},{0.3 / G:.5f},1.00000,1.00000,{-lat:.4f},0.3000,0.0000,"
                             f"{abs(lat):.4f},,,,")
            else:
                lines.append(f"{clock},,,,,,,,,0.0100,0.0200,{0.03 + rng.normal(0, 1e-3):.4f},0.0374")
    (HERE / "physicstoolbox_multi_record.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


if __name__ == "__main__":
    rng = np.random.default_rng(20240501)
    write_phyphox(rng)
    write_sensorlogger(rng)
    write_matlab(rng)
    write_xsens(rng)
    write_shimmer(rng)
    write_arduino(rng)
    write_mapping(rng)
    write_can()
    rng15 = np.random.default_rng(15)
    write_sensorlogger_ios(rng15)
    write_phyphox_custom(rng15)
    write_matlab_struct(rng15)
    write_shimmer_four_rows(rng15)
    write_descriptive_loggers(rng15)
    write_picoquake(np.random.default_rng(12))
    write_physicstoolbox(np.random.default_rng(13))
