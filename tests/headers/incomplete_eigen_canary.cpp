// Not a public header: the fault the header check must catch, built only by the CTest test
// ridgeline_header_check_detects_incomplete_header (tests/headers/CMakeLists.txt). inverse()
// is declared by <Eigen/Core> but defined by <Eigen/LU>, so this does not stand alone; with
// Eigen as a system include directory the compiler would say nothing.
#include <Eigen/Core>

inline Eigen::Matrix3d ridgeline_header_check_canary(const Eigen::Matrix3d& m) { return m.inverse(); }
