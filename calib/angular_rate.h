#pragma once
// The camera's angular rate from two orientations (thesis sec. 4.1.5, eqs.
// 30-33; consecutive frames there, a few frames apart with calib/
// rate_series.h's window):
//
//   Omega_k = 1 / (2 (t_k - t_{k-1})) * theta_k / sin(theta_k) * (A_k - A_k^T)   (30)
//   theta_k = acos((tr(A_k) - 1) / 2)                                            (32)
//   omega_k = [-Omega(2,3), Omega(1,3), -Omega(1,2)]                            (33)
//
// A_k is the rotation from the orientation at t_{k-1} to the one at t_k.
// Eq. 31 writes it A_k = R_k R_{k-1}^T. With R the world -> camera rotation
// (a PnP pose, as the thesis's) that product maps camera k-1's coordinates
// to camera k's, the camera's turn seen backwards: eq. 33 then gives -omega;
// with R camera -> world it is the turn in world axes. The IMU measures in
// its own axes, so the camera's rate must be in the camera's axes: A_k =
// R_{k-1}^T R_k with R camera -> world (eq. 31's product for world -> camera
// poses, transposed). The test of eqs. 30-33 pins the sign and the frame.
//
// theta / sin(theta) -> 1 as theta -> 0 (its series 1 + theta^2 / 6 below
// 1e-4 rad, where acos and sin lose their digits); near pi, A - A^T
// vanishes and the axis is lost: a camera at 20 fps never turns that far
// between frames, so such a step is refused (a tracking failure).

#include <Eigen/Core>
#include <optional>

namespace firebot::calib {

// Eq. 30 with eq. 32 and the limit theta -> 0: the skew-symmetric rate
// matrix of the relative rotation A over dt seconds. nullopt when A turns
// more than max_angle_rad (default 90 deg) or dt <= 0.
std::optional<Eigen::Matrix3d> rate_matrix(const Eigen::Matrix3d& A, double dt, double max_angle_rad = 1.5707963267948966);

// Eq. 33: the rate vector of a skew-symmetric Omega (1-based indices as in the thesis).
Eigen::Vector3d rate_vector(const Eigen::Matrix3d& Omega);

// The rate in the camera frame between orientations R_wc_prev (camera ->
// world at t_prev) and R_wc_next, dt seconds apart: eqs. 30-33 on A =
// R_wc_prev^T R_wc_next.
std::optional<Eigen::Vector3d> camera_rate(const Eigen::Matrix3d& R_wc_prev, const Eigen::Matrix3d& R_wc_next, double dt);

}  // namespace firebot::calib
