// SPDX-License-Identifier: MIT
// Reference timing: imu_tk's accelerometer calibration of its Xsens file as its example program sets it up
// (bias start 32768, 5000 initial still samples, g = 9.81744, every sample), without its verbose output
// (which plots and waits for a key). Prints the calibration; exits 1 when imu_tk's fit fails.
#include <iostream>
#include <vector>

#include "imu_tk/calibration.h"
#include "imu_tk/io_utils.h"

int main(int argc, char** argv)
{
    if (argc < 2) {
        std::cerr << "usage: " << argv[0] << " xsens_acc.mat\n";
        return 64;
    }
    std::vector<imu_tk::TriadData> acc_data;
    imu_tk::importAsciiData(argv[1], acc_data, imu_tk::TIMESTAMP_UNIT_SEC);
    imu_tk::CalibratedTriad init_acc_calib;
    init_acc_calib.setBias(Eigen::Vector3d(32768, 32768, 32768));
    imu_tk::MultiPosCalibration mp_calib;
    mp_calib.setNumInitSamples(5000);
    mp_calib.setInitAccCalibration(init_acc_calib);
    mp_calib.setGravityMagnitude(9.81744);
    mp_calib.enableAccUseMeans(false);
    if (!mp_calib.calibrateAcc(acc_data))
        return 1;
    std::cout << mp_calib.getAccCalib() << std::endl;
    return 0;
}
