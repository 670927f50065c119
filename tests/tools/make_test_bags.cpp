// make_test_bags SEQ OUT.bag OUT_ROS2_DIR: writes an ASL sequence as a ROS 1
// bag and a ROS 2 (sqlite3) bag, the way a thermal stereo driver records
// them: mono16 (or mono8) Image topics /cam0/image_raw and /cam1/image_raw,
// /imu0, and CameraInfo from the sequence's calibration as ROS's
// stereo_image_proc expects it (R and P from OpenCV's stereoRectify).
// For tests/import_cli_test.sh: nothing is downloaded.

#include <iostream>

#include "core/calibration.h"
#include "core/calibration_formats.h"
#include "datasets/asl_dataset.h"
#include "datasets/import/ros1_bag.h"
#include "datasets/import/ros2_bag.h"

namespace {
using namespace firebot;

RosCameraInfo info_of(const CameraModel& camera, const cv::Matx33d& R, const cv::Matx34d& P, const std::string& frame) {
  RosCameraInfo info;
  info.width = camera.resolution.width;
  info.height = camera.resolution.height;
  info.distortion_model = "plumb_bob";
  info.D = camera.distortion;
  info.K = camera.K;
  info.R = R;
  info.P = P;
  info.frame_id = frame;
  return info;
}

Ros2Stamp stamp2(TimestampNs t) {
  return {static_cast<std::int32_t>(t / 1'000'000'000LL), static_cast<std::uint32_t>(t % 1'000'000'000LL)};
}

std::vector<std::uint8_t> bytes_of(const cv::Mat& m) {
  std::vector<std::uint8_t> out(m.total() * m.elemSize());
  for (int r = 0; r < m.rows; ++r)
    std::copy(m.ptr(r), m.ptr(r) + m.cols * static_cast<int>(m.elemSize()),
              out.begin() + static_cast<std::ptrdiff_t>(r) * m.cols * static_cast<std::ptrdiff_t>(m.elemSize()));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: make_test_bags SEQ OUT.bag OUT_ROS2_DIR\n";
    return 1;
  }
  try {
    const AslDataset ds(argv[1]);
    const StereoCalibration stereo = ds.calibration().value();
    const Rectification rect = build_rectification(stereo, 0.0);
    const RosCameraInfo left = info_of(stereo.left, rect.R1, rect.P1, "cam0");
    const RosCameraInfo right = info_of(stereo.right, rect.R2, rect.P2, "cam1");

    Ros1BagWriter bag(argv[2]);
    Ros2BagWriter bag2(argv[3]);
    const int t_left = bag2.add_topic("/cam0/image_raw", "sensor_msgs/msg/Image");
    const int t_right = bag2.add_topic("/cam1/image_raw", "sensor_msgs/msg/Image");
    const int t_imu = bag2.add_topic("/imu0", "sensor_msgs/msg/Imu");
    const int t_li = bag2.add_topic("/cam0/camera_info", "sensor_msgs/msg/CameraInfo");
    const int t_ri = bag2.add_topic("/cam1/camera_info", "sensor_msgs/msg/CameraInfo");
    std::size_t k = 0;
    const auto& imu = ds.imu();
    for (std::size_t i = 0; i < ds.pairs().size(); ++i) {
      const StereoFrame f = ds.load_pair(i);
      const TimestampNs tl = ds.pairs()[i].left.t_ns, tr = ds.pairs()[i].right.t_ns;
      while (k < imu.size() && imu[k].t_ns <= tl) {
        bag.imu("/imu0", imu[k]);
        bag2.write(t_imu, imu[k].t_ns, encode_ros2_imu(stamp2(imu[k].t_ns), imu[k].gyro.val, imu[k].accel.val));
        ++k;
      }
      bag.camera_info("/cam0/camera_info", tl, left);
      bag.camera_info("/cam1/camera_info", tr, right);
      bag2.write(t_li, tl, encode_ros2_camera_info(stamp2(tl), left));
      bag2.write(t_ri, tr, encode_ros2_camera_info(stamp2(tr), right));
      const bool wide = f.left.source_bit_depth == 16;
      const cv::Mat l = wide ? f.left.raw16 : f.left.img8, r = wide ? f.right.raw16 : f.right.img8;
      const std::string enc = wide ? "mono16" : "mono8";
      bag.image("/cam0/image_raw", tl, l, enc, "cam0", 3'000'000);
      bag.image("/cam1/image_raw", tr, r, enc, "cam1", 3'000'000);
      const auto step = static_cast<std::uint32_t>(l.cols * (wide ? 2 : 1));
      bag2.write(t_left, tl + 3'000'000,
                 encode_ros2_image(stamp2(tl), "cam0", enc, static_cast<std::uint32_t>(l.cols),
                                   static_cast<std::uint32_t>(l.rows), step, bytes_of(l)));
      bag2.write(t_right, tr + 3'000'000,
                 encode_ros2_image(stamp2(tr), "cam1", enc, static_cast<std::uint32_t>(r.cols),
                                   static_cast<std::uint32_t>(r.rows), step, bytes_of(r)));
    }
    for (; k < imu.size(); ++k) {
      bag.imu("/imu0", imu[k]);
      bag2.write(t_imu, imu[k].t_ns, encode_ros2_imu(stamp2(imu[k].t_ns), imu[k].gyro.val, imu[k].accel.val));
    }
    bag.close();
    bag2.close();
  } catch (const std::exception& e) {
    std::cerr << "make_test_bags: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
