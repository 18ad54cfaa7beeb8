// SPDX-License-Identifier: MIT
// acceld's event loop: one epoll over the listening socket, the clients, the sampler's eventfd, timers
// (status, watchdog), the fit worker's eventfd and a signalfd. Publishes samples from the ring to
// watchers, answers requests, runs the calibration session. Nothing here throws or blocks.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "common/status.h"
#include "daemon/calibration_store.h"
#include "daemon/config.h"
#include "daemon/sensor_runtime.h"

namespace acceld::daemon {

class Server {
public:
    Server(const Config& config, SensorRuntime& sensor, CalibrationStore& store);
    ~Server();
    Server(const Server&) = delete;
    Server& operator=(const Server&) = delete;

    // Takes the socket systemd passed (sd_listen_fds) or binds config.socket.path.
    Status open_socket();

    // Serves until SIGTERM or SIGINT; returns the process exit status.
    int run();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

} // namespace acceld::daemon
