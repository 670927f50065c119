#!/usr/bin/env python3
"""Writes the seed inputs of tests/fuzz/corpus/<target>/seed-* (checked in;
rerun after changing a format). Regression inputs (regress-*) are added by
hand after a finding and never rewritten here. Standard library only."""
import os
import struct
import sys
import zlib

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")
repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def put(target, name, data):
    d = os.path.join(root, target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(d, "seed-" + name), "wb") as f:
        f.write(data)


def read(path):
    with open(os.path.join(repo, path), "rb") as f:
        return f.read()


# ---- EuRoC sensor.yaml ------------------------------------------------------
T_BS = "T_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n"
cam = ("%YAML:1.0\nsensor_type: camera\ncomment: \"left\"\n" + T_BS + "rate_hz: 30.0\nresolution: [160, 128]\n"
       "camera_model: pinhole\nintrinsics: [100.0, 100.0, 80.0, 64.0]\ndistortion_model: radial-tangential\n"
       "distortion_coefficients: [0.01, -0.002, 0.0, 0.0]\n")
put("calib_euroc", "camera.yaml", cam)
put("calib_euroc", "camera-template.yaml", read("configs/templates/camera_sensor.yaml"))
put("calib_euroc", "imu.yaml", "sensor_type: imu\n" + T_BS + "rate_hz: 200.0\ngyroscope_noise_density: 0.00017\n"
    "gyroscope_random_walk: 2.0e-05\naccelerometer_noise_density: 0.002\naccelerometer_random_walk: 0.003\n")
put("calib_euroc", "flow.yaml", "resolution: [160, 128]\nintrinsics: [.nan, 0, -1, 1e400]\nT_BS: {rows: 4, cols: 4, data: [1]}\n")

# ---- OpenCV FileStorage (first byte: 0 yaml, 1 xml, 2 json) -------------------
K = "[100., 0., 80., 0., 100., 64., 0., 0., 1.]"
yaml = ("%YAML:1.0\n---\nimage_width: 160\nimage_height: 128\n"
        "K1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: " + K + "\n"
        "D1: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [0., 0., 0., 0., 0.]\n"
        "K2: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: " + K + "\n"
        "D2: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n   data: [0., 0., 0., 0.]\n"
        "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [1., 0., 0., 0., 1., 0., 0., 0., 1.]\n"
        "T: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [-0.1, 0., 0.]\n")
put("calib_opencv", "stereo.yaml", b"\x00" + yaml.encode())
xml = ('<?xml version="1.0"?>\n<opencv_storage>\n<image_width>160</image_width>\n<image_height>128</image_height>\n'
       '<K1 type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt><data>100. 0. 80. 0. 100. 64. 0. 0. 1.</data></K1>\n'
       '<D1 type_id="opencv-matrix"><rows>1</rows><cols>4</cols><dt>d</dt><data>0. 0. 0. 0.</data></D1>\n'
       '<K2 type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt><data>100. 0. 80. 0. 100. 64. 0. 0. 1.</data></K2>\n'
       '<D2 type_id="opencv-matrix"><rows>1</rows><cols>4</cols><dt>d</dt><data>0. 0. 0. 0.</data></D2>\n'
       '<R type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt><data>1. 0. 0. 0. 1. 0. 0. 0. 1.</data></R>\n'
       '<T type_id="opencv-matrix"><rows>3</rows><cols>1</cols><dt>d</dt><data>-0.1 0. 0.</data></T>\n</opencv_storage>\n')
put("calib_opencv", "stereo.xml", b"\x01" + xml.encode())
def jm(r, c, d):
    return '{"type_id": "opencv-matrix", "rows": %d, "cols": %d, "dt": "d", "data": %s}' % (r, c, d)
js = ('{"image_width": 160, "image_height": 128, "K1": ' + jm(3, 3, K) + ', "D1": ' + jm(1, 4, "[0,0,0,0]") +
      ', "K2": ' + jm(3, 3, K) + ', "D2": ' + jm(1, 4, "[0,0,0,0]") + ', "R": ' + jm(3, 3, "[1,0,0,0,1,0,0,0,1]") +
      ', "T": ' + jm(3, 1, "[-0.1,0,0]") + '}\n')
put("calib_opencv", "stereo.json", b"\x02" + js.encode())

# ---- ROS camera_info, Kalibr camchain, Kalibr imu -----------------------------
put("calib_ros", "camera_info.yaml",
    "image_width: 160\nimage_height: 128\ncamera_name: left\n"
    "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [100, 0, 80, 0, 100, 64, 0, 0, 1]\n"
    "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0, 0, 0, 0, 0]\n"
    "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
    "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [100, 0, 80, -10, 0, 100, 64, 0, 0, 0, 1, 0]\n")
put("calib_ros", "camchain.yaml",
    "cam0:\n  camera_model: pinhole\n  intrinsics: [100, 100, 80, 64]\n  distortion_model: radtan\n"
    "  distortion_coeffs: [0, 0, 0, 0]\n  resolution: [160, 128]\n  rostopic: /left\n"
    "  T_cam_imu:\n  - [1, 0, 0, 0]\n  - [0, 1, 0, 0]\n  - [0, 0, 1, 0]\n  - [0, 0, 0, 1]\n"
    "cam1:\n  camera_model: pinhole\n  intrinsics: [100, 100, 80, 64]\n  distortion_model: radtan\n"
    "  distortion_coeffs: [0, 0, 0, 0]\n  resolution: [160, 128]\n  rostopic: /right\n"
    "  T_cn_cnm1:\n  - [1, 0, 0, -0.1]\n  - [0, 1, 0, 0]\n  - [0, 0, 1, 0]\n  - [0, 0, 0, 1]\n")
put("calib_ros", "kalibr_imu.yaml",
    "imu0:\n  accelerometer_noise_density: 0.002\n  accelerometer_random_walk: 0.003\n"
    "  gyroscope_noise_density: 0.00017\n  gyroscope_random_walk: 2.0e-05\n  rostopic: /imu\n  update_rate: 200.0\n")

# ---- ASL csv ----------------------------------------------------------------
put("asl_csv", "camera.csv", "#timestamp [ns],filename\n1000000000,1000000000.png\n1050000000,1050000000.png\n")
put("asl_csv", "imu.csv", "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n1000000000,0.01,0.02,0.03,0.1,0.2,9.81\n"
    "1005000000,0.01,0.02,0.03,0.1,0.2,9.81\n")
put("asl_csv", "gt17.csv", "#timestamp, p_x, p_y, p_z, q_w, q_x, q_y, q_z, v_x, v_y, v_z, b_w_x, b_w_y, b_w_z, b_a_x, b_a_y, b_a_z\n"
    "1000000000,0,0,0,1,0,0,0,0.1,0,0,0,0,0,0,0,0\n1005000000,0.001,0,0,1,0,0,0,0.1,0,0,0,0,0,0,0,0\n")
put("asl_csv", "tum.txt", "# timestamp tx ty tz qx qy qz qw\n1.000000000 0 0 0 0 0 0 1\n1.050000000 0.01 0 0 0 0 0 1\n")
put("asl_csv", "crlf_bom.csv", b"\xef\xbb\xbf#timestamp [ns],filename\r\n1000000000,1000000000.png\r\n")

# ---- PNG --------------------------------------------------------------------
def png(width, height, bit_depth, color_type, raw_rows):
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xffffffff)
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw_rows)) + chunk(b"IEND", b"")

w, h = 8, 6
rows8 = b"".join(b"\x00" + bytes((x * 30 + y * 7) & 255 for x in range(w)) for y in range(h))
rows16 = b"".join(b"\x00" + b"".join(struct.pack(">H", 7000 + x * 100 + y) for x in range(w)) for y in range(h))
rows_rgb = b"".join(b"\x00" + b"".join(bytes([v, v, v]) for v in range(w)) for y in range(h))
put("png", "gray8.png", png(w, h, 8, 0, rows8))
put("png", "gray16.png", png(w, h, 16, 0, rows16))
put("png", "rgb8.png", png(w, h, 8, 2, rows_rgb))
put("png", "truncated16.png", png(w, h, 16, 0, rows16)[:60])
put("png", "huge.png", png(100000, 100000, 16, 0, b"\x00" * 16))

# ---- ROS 2 CDR (first byte: 0 Image, 1 CompressedImage, 2 Imu, 3 CameraInfo, 4 TFMessage)
class Cdr:
    def __init__(self):
        self.b = bytearray(b"\x00\x01\x00\x00")
    def align(self, n):
        while (len(self.b) - 4) % n:
            self.b.append(0)
    def u8(self, v): self.b += struct.pack("<B", v)
    def u32(self, v): self.align(4); self.b += struct.pack("<I", v)
    def i32(self, v): self.align(4); self.b += struct.pack("<i", v)
    def f64(self, v): self.align(8); self.b += struct.pack("<d", v)
    def string(self, s): self.u32(len(s) + 1); self.b += s.encode() + b"\x00"
    def bytes_(self, d): self.u32(len(d)); self.b += d
    def header(self, frame): self.i32(1); self.u32(500); self.string(frame)

c = Cdr(); c.header("left"); c.u32(2); c.u32(3); c.string("mono16"); c.u8(0); c.u32(6); c.bytes_(bytes(range(12)))
put("cdr_ros2", "image_mono16", b"\x00" + c.b)
c = Cdr(); c.header("left"); c.u32(2); c.u32(2); c.string("mono8"); c.u8(0); c.u32(2); c.bytes_(bytes([1, 2, 3, 4]))
put("cdr_ros2", "image_mono8", b"\x00" + c.b)
c = Cdr(); c.header("left"); c.string("png"); c.bytes_(png(2, 2, 8, 0, b"\x00\x01\x02\x00\x03\x04"))
put("cdr_ros2", "compressed_png", b"\x01" + c.b)
c = Cdr(); c.header("imu")
for v in [0, 0, 0, 1] + [0] * 9 + [0.1, 0.2, 0.3] + [0] * 9 + [0, 0, 9.81]:
    c.f64(v)
put("cdr_ros2", "imu", b"\x02" + c.b)
c = Cdr(); c.header("left"); c.u32(128); c.u32(160); c.string("plumb_bob"); c.u32(5)
for v in [0] * 5 + [100, 0, 80, 0, 100, 64, 0, 0, 1] + [1, 0, 0, 0, 1, 0, 0, 0, 1] + [100, 0, 80, -10, 0, 100, 64, 0, 0, 0, 1, 0]:
    c.f64(v)
put("cdr_ros2", "camera_info", b"\x03" + c.b)
c = Cdr(); c.u32(1); c.header("imu"); c.string("left")
for v in [0.1, 0, 0, 0, 0, 0, 1]:
    c.f64(v)
put("cdr_ros2", "tf", b"\x04" + c.b)

# ---- JSON: run file, baseline, configs --------------------------------------
put("baseline", "slam-garage.json", read("reports/baselines/slam-garage-hot-150.json"))
put("baseline", "small.json", '{"schema": "firebot.bench/1", "results": [{"dataset": "tiny", "pipeline": "orb", '
    '"metrics": {"match_rate": {"mean": 0.5, "std": 0.1}, "keypoints": 300, "entropy": 2.0, "speed_ratio": 1.0}}]}\n')
put("config_json", "thermal.json", read("configs/thermal.json"))
for name in sorted(os.listdir(os.path.join(repo, "configs/slam"))):
    put("config_json", "slam-" + name, read("configs/slam/" + name))
import json
run = json.loads(read("reports/baselines/tiny-thesis.json"))
run["results"] = run["results"][:2]
for target in ("run_file", "baseline"):
    put(target, "tiny-2results.json", json.dumps(run, separators=(",", ":")) + "\n")
run["completed"], run["error"], run["results"] = False, "stopped", []
put("run_file", "incomplete.json", json.dumps(run) + "\n")
print("seeds written under", root)
