// SPDX-License-Identifier: MIT
// Access control with real second users: whoever may open the socket (its group) reads; only root and
// members of socket.admin_group may calibrate, cancel or reset, checked by the daemon with SO_PEERCRED;
// everyone else gets a "permission" ERROR (accelctl exits 77). No request makes the daemon open or
// write a path the client names.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <grp.h>
#include <gtest/gtest.h>
#include <pwd.h>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/hardening/daemon_harness.h"

#ifndef ACCELCTL_PATH
#error "ACCELCTL_PATH must name the accelctl executable"
#endif

namespace acceld::hardening {
namespace {

int run_command(const std::string& command)
{
    const int st = std::system(command.c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

// Users and groups with names unique to this run, created for the suite and removed after it.
struct Accounts {
    std::string tag = std::to_string(::getpid());
    std::string socket_group = "acchs" + tag;
    std::string admin_group = "accha" + tag;
    std::string reader = "acchr" + tag;
    std::string admin = "acchadm" + tag;
    std::string outsider = "accho" + tag;
    bool created = false;

    bool create()
    {
        created = true;
        return run_command("groupadd " + socket_group) == 0 && run_command("groupadd " + admin_group) == 0
            && run_command("useradd -M -N -s /usr/sbin/nologin -g " + socket_group + " " + reader) == 0
            && run_command("useradd -M -N -s /usr/sbin/nologin -g " + socket_group + " -G " + admin_group
                   + " " + admin)
            == 0
            && run_command("useradd -M -U -s /usr/sbin/nologin " + outsider) == 0;
    }
    void remove()
    {
        if (!created)
            return;
        for (const auto& u : { reader, admin, outsider })
            run_command("userdel " + u + " 2>/dev/null");
        for (const auto& g : { socket_group, admin_group })
            run_command("groupdel " + g + " 2>/dev/null");
    }

    // The credentials a login of `user` gets: its uid, primary group and every group it belongs to.
    static Credentials of(const std::string& user)
    {
        Credentials c { static_cast<uid_t>(-1), static_cast<gid_t>(-1), {} };
        passwd* pw = ::getpwnam(user.c_str());
        if (pw == nullptr)
            return c;
        c.uid = pw->pw_uid;
        c.gid = pw->pw_gid;
        int n = 64;
        std::vector<gid_t> groups(static_cast<size_t>(n));
        if (::getgrouplist(user.c_str(), pw->pw_gid, groups.data(), &n) >= 0) {
            groups.resize(static_cast<size_t>(n));
            c.groups = groups;
        }
        return c;
    }
};

// Runs in the child, as the user: connects and sends each privileged and unprivileged request; one
// line per request, "<cmd> <class> <code>", or "CONNECT <errno>" when the socket refuses the user.
std::string try_requests(const std::string& socket)
{
    Client c;
    if (const int e = c.connect(socket); e != 0)
        return "CONNECT " + std::to_string(e);
    if (!c.read_json(3000))
        return "NO VERSION";
    std::string out;
    for (const char* cmd : { "read", "status", "calibration", "calibrate", "calibrate_cancel",
             "calibration_reset", "simulate_fault", "level", "level_zero", "level_cancel", "level_clear" }) {
        json req = { { "cmd", cmd } };
        if (std::string(cmd) == "calibrate")
            req["dry_run"] = true;
        if (std::string(cmd) == "simulate_fault")
            req["fault"] = "clear";
        std::optional<json> reply;
        // A read may come before the first sample: ask again briefly.
        for (int i = 0; i < 40; ++i) {
            reply = c.request(req, 3000, false);
            if (!reply || std::string(cmd) != "read" || (*reply)["class"] == "SAMPLE")
                break;
            ::usleep(50000);
        }
        out += std::string(cmd) + " " + (reply ? reply->value("class", "?") : "NONE") + " "
            + (reply ? reply->value("code", "-") : "-") + "\n";
    }
    return out;
}

// A copy of accelctl that the test users can execute: the build tree may sit below a directory only
// root can enter (a clone in a mktemp -d folder is 0700).
std::string accelctl_copy;

// Runs accelctl as the user and reports its exit status.
std::string accelctl_reset(const std::string& socket)
{
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::execl(accelctl_copy.c_str(), accelctl_copy.c_str(), "--socket", socket.c_str(), "calibration",
            "reset", static_cast<char*>(nullptr));
        ::_exit(126);
    }
    int st = 0;
    ::waitpid(pid, &st, 0);
    return std::to_string(WIFEXITED(st) ? WEXITSTATUS(st) : -1);
}

class HardeningAccessControl : public ::testing::Test {
protected:
    static void SetUpTestSuite()
    {
        if (::geteuid() != 0)
            return;
        accounts_ = new Accounts;
        ok_ = accounts_->create();
        char tmpl[] = "/tmp/acceld-accelctl-XXXXXX";
        if (::mkdtemp(tmpl) == nullptr) {
            ok_ = false;
            return;
        }
        namespace fs = std::filesystem;
        fs::permissions(tmpl,
            fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read
                | fs::perms::others_exec);
        accelctl_copy = std::string(tmpl) + "/accelctl";
        std::error_code ec;
        fs::copy_file(ACCELCTL_PATH, accelctl_copy, ec);
        ok_ = ok_ && !ec;
    }
    static void TearDownTestSuite()
    {
        if (!accelctl_copy.empty())
            std::filesystem::remove_all(std::filesystem::path(accelctl_copy).parent_path());
        if (accounts_)
            accounts_->remove();
        delete accounts_;
        accounts_ = nullptr;
    }
    void SetUp() override
    {
        if (::geteuid() != 0)
            GTEST_SKIP() << "needs root to create the second users (useradd, groupadd) and run as them";
        ASSERT_TRUE(ok_) << "could not create the test users and groups";
        DaemonOptions o;
        o.config_toml = "[socket]\ngroup = \"" + accounts_->socket_group
            + "\"\nmode = \"0660\"\nadmin_group = \"" + accounts_->admin_group + "\"\n";
        daemon_ = std::make_unique<Daemon>(dir_, o);
        std::string error;
        ASSERT_TRUE(daemon_->start(error)) << error;
    }

    static std::map<std::string, std::string> parse(const std::string& out)
    {
        std::map<std::string, std::string> m;
        size_t pos = 0;
        while (pos < out.size()) {
            const size_t nl = out.find('\n', pos);
            const std::string line = out.substr(pos, nl - pos);
            const size_t sp = line.find(' ');
            m[line.substr(0, sp)] = line.substr(sp + 1);
            pos = nl == std::string::npos ? out.size() : nl + 1;
        }
        return m;
    }

    static Accounts* accounts_;
    static bool ok_;
    TempDir dir_ { "access" };
    std::unique_ptr<Daemon> daemon_;
};
Accounts* HardeningAccessControl::accounts_ = nullptr;
bool HardeningAccessControl::ok_ = false;

TEST_F(HardeningAccessControl, SocketGroupMemberReadsButIsRefusedCalibrationCommands)
{
    auto out = run_as(Accounts::of(accounts_->reader), 30000, try_requests, daemon_->socket_path());
    ASSERT_TRUE(out) << "the child running as " << accounts_->reader << " failed";
    auto r = parse(*out);
    EXPECT_EQ(r["read"], "SAMPLE -") << *out;
    EXPECT_EQ(r["status"], "STATUS -") << *out;
    EXPECT_EQ(r["calibration"], "CALIBRATION -") << *out;
    EXPECT_EQ(r["calibrate"], "ERROR permission") << *out;
    EXPECT_EQ(r["calibrate_cancel"], "ERROR permission") << *out;
    EXPECT_EQ(r["calibration_reset"], "ERROR permission") << *out;
    EXPECT_EQ(r["simulate_fault"], "ERROR permission") << *out;
    EXPECT_EQ(r["level"], "LEVEL -") << *out;
    EXPECT_EQ(r["level_zero"], "ERROR permission") << *out;
    EXPECT_EQ(r["level_cancel"], "ERROR permission") << *out;
    EXPECT_EQ(r["level_clear"], "ERROR permission") << *out;
}

TEST_F(HardeningAccessControl, AdminGroupMemberMayCalibrateCancelAndReset)
{
    auto out = run_as(Accounts::of(accounts_->admin), 30000, try_requests, daemon_->socket_path());
    ASSERT_TRUE(out);
    auto r = parse(*out);
    EXPECT_EQ(r["read"], "SAMPLE -") << *out;
    EXPECT_EQ(r["calibrate"], "PROGRESS -") << *out;
    EXPECT_EQ(r["calibrate_cancel"], "PROGRESS -") << *out;
    EXPECT_EQ(r["calibration_reset"], "CALIBRATION -") << *out;
    EXPECT_EQ(r["simulate_fault"], "FAULT -") << *out;
    EXPECT_EQ(r["level_zero"], "PROGRESS -") << *out;
    EXPECT_EQ(r["level_cancel"], "PROGRESS -") << *out;
    EXPECT_EQ(r["level_clear"], "LEVEL -") << *out;
}

TEST_F(HardeningAccessControl, RootMayCalibrate)
{
    const std::string out = try_requests(daemon_->socket_path());
    auto r = parse(out);
    EXPECT_EQ(r["calibrate"], "PROGRESS -") << out;
    EXPECT_EQ(r["calibration_reset"], "CALIBRATION -") << out;
}

TEST_F(HardeningAccessControl, UserOutsideTheSocketGroupCannotConnect)
{
    auto out = run_as(Accounts::of(accounts_->outsider), 30000, try_requests, daemon_->socket_path());
    ASSERT_TRUE(out);
    EXPECT_EQ(*out, "CONNECT " + std::to_string(EACCES));
}

TEST_F(HardeningAccessControl, AccelctlExits77WhenRefused)
{
    auto reader = run_as(Accounts::of(accounts_->reader), 30000, accelctl_reset, daemon_->socket_path());
    ASSERT_TRUE(reader);
    EXPECT_EQ(*reader, "77");
    auto admin = run_as(Accounts::of(accounts_->admin), 30000, accelctl_reset, daemon_->socket_path());
    ASSERT_TRUE(admin);
    EXPECT_EQ(*admin, "0");
}

TEST_F(HardeningAccessControl, NoRequestWritesOrOpensAPathTheClientNames)
{
    const std::string bait = dir_.file("bait");
    const std::vector<std::string> before = list_dir(daemon_->state_dir());
    Client c;
    ASSERT_EQ(c.connect(daemon_->socket_path()), 0);
    ASSERT_TRUE(c.read_json(2000));
    const std::vector<json> requests = {
        { { "cmd", "calibrate" }, { "path", bait + "1" } },
        { { "cmd", "calibrate" }, { "file", bait + "2" }, { "dry_run", false } },
        { { "cmd", "calibrate" }, { "method", "../../../" + bait + "3" } },
        { { "cmd", "calibration" }, { "path", bait + "4" } },
        { { "cmd", "calibration" }, { "export", bait + "5" } },
        { { "cmd", "calibration_reset" }, { "path", bait + "6" } },
        { { "cmd", "calibration_reset" }, { "file", "/etc/passwd" } },
        { { "cmd", "watch" }, { "file", bait + "7" } },
        { { "cmd", "status" }, { "state_dir", dir_.path() } },
        { { "cmd", "../" + bait + "8" } },
    };
    for (const auto& req : requests) {
        auto reply = c.request(req);
        ASSERT_TRUE(reply) << req.dump();
        EXPECT_EQ((*reply)["class"], "ERROR") << req.dump() << " -> " << reply->dump();
        std::printf("%s -> %s\n", req.dump().c_str(), reply->dump().c_str());
    }
    for (int i = 1; i <= 8; ++i)
        EXPECT_FALSE(file_exists(bait + std::to_string(i))) << bait << i;
    EXPECT_TRUE(file_exists("/etc/passwd"));
    EXPECT_EQ(list_dir(daemon_->state_dir()), before);
    // The connection and the daemon carry on.
    auto status = c.request({ { "cmd", "status" } });
    ASSERT_TRUE(status);
    EXPECT_EQ((*status)["class"], "STATUS");
}

} // namespace
} // namespace acceld::hardening

namespace acceld::hardening {
namespace {

// Runs in the child, as the user: how its one connection was greeted ("VERSION", or the ERROR's code).
std::string greeting(const std::string& socket)
{
    Client c;
    if (const int e = c.connect(socket); e != 0)
        return "CONNECT " + std::to_string(e);
    auto first = c.read_json(3000);
    if (!first)
        return "NONE";
    return (*first)["class"] == "ERROR" ? (*first)["code"].get<std::string>()
                                        : (*first)["class"].get<std::string>();
}

// One user holding every ordinary slot does not lock out the administrators: the last admin_reserve
// slots are theirs. Before, the 64 slots went to whoever connected first.
TEST_F(HardeningAccessControl, SlotsReservedForAdministratorsStayFreeForThem)
{
    daemon_.reset();
    TempDir dir("reserve");
    DaemonOptions o;
    o.config_toml = "[socket]\ngroup = \"" + accounts_->socket_group + "\"\nmode = \"0660\"\nadmin_group = \""
        + accounts_->admin_group + "\"\nmax_clients = 4\nadmin_reserve = 2\n";
    Daemon d(dir, o);
    std::string error;
    ASSERT_TRUE(d.start(error)) << error;
    // Two ordinary slots, held here (the connections are root's, but count as any client's).
    std::vector<Client> held(2);
    for (auto& c : held) {
        ASSERT_EQ(c.connect(d.socket_path()), 0);
        ASSERT_TRUE(c.read_json(3000));
    }
    auto reader = run_as(Accounts::of(accounts_->reader), 30000, greeting, d.socket_path());
    ASSERT_TRUE(reader);
    EXPECT_EQ(*reader, "too_many_clients");
    auto admin = run_as(Accounts::of(accounts_->admin), 30000, greeting, d.socket_path());
    ASSERT_TRUE(admin);
    EXPECT_EQ(*admin, "VERSION");
    Client root;
    ASSERT_EQ(root.connect(d.socket_path()), 0);
    ASSERT_TRUE(root.read_json(3000)); // VERSION
    auto s = root.request({ { "cmd", "status" } });
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["admin"]["reserved_slots"], 2);
    EXPECT_EQ((*s)["admin"]["who"], "root and the members of " + accounts_->admin_group);
}

} // namespace
} // namespace acceld::hardening
