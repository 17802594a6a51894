/* scoop-toss message layouts for C and C++ peers (little-endian, packed by
 * their explicit padding fields). Generated from src/messages.rs by
 * tests/peer_bindings.rs: do not edit; `SCOOP_BLESS=1 cargo test --test
 * peer_bindings` rewrites it. The field meanings, services and codes are
 * in the README, "Pairing a robot side". */
#ifndef SCOOP_TOSS_MESSAGES_H
#define SCOOP_TOSS_MESSAGES_H

#include <stddef.h>
#include <stdint.h>

#if defined(__cplusplus)
#define SCOOP_STATIC_ASSERT static_assert
#else
#define SCOOP_STATIC_ASSERT _Static_assert
#endif

#define SCOOP_TOSS_LAYOUT_VERSION 1
#define SCOOP_TOSS_NUM_JOINTS 12
#define SCOOP_TOSS_MAX_OBJECTS 16

/* iceoryx2 type name: "scoop_toss::RobotStateMsg/v1" */
typedef struct {
    uint64_t sequence;
    uint64_t timestamp_ns;
    float orientation[4];
    float gyro[3];
    float accel[3];
    float q[12];
    float dq[12];
    float tau_est[12];
    uint32_t status;
    uint32_t _pad;
} scoop_robot_state_msg;
SCOOP_STATIC_ASSERT(sizeof(scoop_robot_state_msg) == 208, "scoop_robot_state_msg size");
SCOOP_STATIC_ASSERT(offsetof(scoop_robot_state_msg, sequence) == 0, "scoop_robot_state_msg.sequence offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_robot_state_msg, timestamp_ns) == 8, "scoop_robot_state_msg.timestamp_ns offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_robot_state_msg, orientation) == 16, "scoop_robot_state_msg.orientation offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_robot_state_msg, gyro) == 32, "scoop_robot_state_msg.gyro offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_robot_state_msg, accel) == 44, "scoop_robot_state_msg.accel offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_robot_state_msg, q) == 56, "scoop_robot_state_msg.q offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_robot_state_msg, dq) == 104, "scoop_robot_state_msg.dq offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_robot_state_msg, tau_est) == 152, "scoop_robot_state_msg.tau_est offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_robot_state_msg, status) == 200, "scoop_robot_state_msg.status offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_robot_state_msg, _pad) == 204, "scoop_robot_state_msg._pad offset");

/* iceoryx2 type name: "scoop_toss::ObjectEntry/v1" */
typedef struct {
    float position[3];
    uint32_t collected;
} scoop_object_entry;
SCOOP_STATIC_ASSERT(sizeof(scoop_object_entry) == 16, "scoop_object_entry size");
SCOOP_STATIC_ASSERT(offsetof(scoop_object_entry, position) == 0, "scoop_object_entry.position offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_object_entry, collected) == 12, "scoop_object_entry.collected offset");

/* iceoryx2 type name: "scoop_toss::ObjectsMsg/v1" */
typedef struct {
    uint64_t sequence;
    uint64_t timestamp_ns;
    uint32_t count;
    uint32_t _pad;
    scoop_object_entry objects[16];
} scoop_objects_msg;
SCOOP_STATIC_ASSERT(sizeof(scoop_objects_msg) == 280, "scoop_objects_msg size");
SCOOP_STATIC_ASSERT(offsetof(scoop_objects_msg, sequence) == 0, "scoop_objects_msg.sequence offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_objects_msg, timestamp_ns) == 8, "scoop_objects_msg.timestamp_ns offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_objects_msg, count) == 16, "scoop_objects_msg.count offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_objects_msg, _pad) == 20, "scoop_objects_msg._pad offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_objects_msg, objects) == 24, "scoop_objects_msg.objects offset");

/* iceoryx2 type name: "scoop_toss::JointCmdMsg/v1" */
typedef struct {
    uint64_t sequence;
    uint64_t state_sequence;
    float q_target[12];
    float kp[12];
    float kd[12];
    uint8_t expert;
    uint8_t mode;
    uint8_t _pad[6];
    uint32_t fault_flags;
    uint32_t _pad2;
} scoop_joint_cmd_msg;
SCOOP_STATIC_ASSERT(sizeof(scoop_joint_cmd_msg) == 176, "scoop_joint_cmd_msg size");
SCOOP_STATIC_ASSERT(offsetof(scoop_joint_cmd_msg, sequence) == 0, "scoop_joint_cmd_msg.sequence offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_joint_cmd_msg, state_sequence) == 8, "scoop_joint_cmd_msg.state_sequence offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_joint_cmd_msg, q_target) == 16, "scoop_joint_cmd_msg.q_target offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_joint_cmd_msg, kp) == 64, "scoop_joint_cmd_msg.kp offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_joint_cmd_msg, kd) == 112, "scoop_joint_cmd_msg.kd offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_joint_cmd_msg, expert) == 160, "scoop_joint_cmd_msg.expert offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_joint_cmd_msg, mode) == 161, "scoop_joint_cmd_msg.mode offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_joint_cmd_msg, _pad) == 162, "scoop_joint_cmd_msg._pad offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_joint_cmd_msg, fault_flags) == 168, "scoop_joint_cmd_msg.fault_flags offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_joint_cmd_msg, _pad2) == 172, "scoop_joint_cmd_msg._pad2 offset");

/* iceoryx2 type name: "scoop_toss::TeleopMsg/v1" */
typedef struct {
    uint64_t sequence;
    uint32_t mode_request;
    uint32_t scoop_button;
    float stick[2];
    uint32_t _pad[2];
} scoop_teleop_msg;
SCOOP_STATIC_ASSERT(sizeof(scoop_teleop_msg) == 32, "scoop_teleop_msg size");
SCOOP_STATIC_ASSERT(offsetof(scoop_teleop_msg, sequence) == 0, "scoop_teleop_msg.sequence offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_teleop_msg, mode_request) == 8, "scoop_teleop_msg.mode_request offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_teleop_msg, scoop_button) == 12, "scoop_teleop_msg.scoop_button offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_teleop_msg, stick) == 16, "scoop_teleop_msg.stick offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_teleop_msg, _pad) == 24, "scoop_teleop_msg._pad offset");

/* iceoryx2 type name: "scoop_toss::TelemetryMsg/v1" */
typedef struct {
    uint64_t sequence;
    uint64_t ticks;
    uint64_t latency_p50_ns;
    uint64_t latency_p99_ns;
    uint64_t latency_max_ns;
    uint64_t deadline_misses;
    uint64_t expert_switches;
    uint64_t faults[6];
    uint8_t mode;
    uint8_t expert;
    uint8_t io_status;
    uint8_t _pad;
    uint32_t records_dropped;
} scoop_telemetry_msg;
SCOOP_STATIC_ASSERT(sizeof(scoop_telemetry_msg) == 112, "scoop_telemetry_msg size");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, sequence) == 0, "scoop_telemetry_msg.sequence offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, ticks) == 8, "scoop_telemetry_msg.ticks offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, latency_p50_ns) == 16, "scoop_telemetry_msg.latency_p50_ns offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, latency_p99_ns) == 24, "scoop_telemetry_msg.latency_p99_ns offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, latency_max_ns) == 32, "scoop_telemetry_msg.latency_max_ns offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, deadline_misses) == 40, "scoop_telemetry_msg.deadline_misses offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, expert_switches) == 48, "scoop_telemetry_msg.expert_switches offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, faults) == 56, "scoop_telemetry_msg.faults offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, mode) == 104, "scoop_telemetry_msg.mode offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, expert) == 105, "scoop_telemetry_msg.expert offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, io_status) == 106, "scoop_telemetry_msg.io_status offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, _pad) == 107, "scoop_telemetry_msg._pad offset");
SCOOP_STATIC_ASSERT(offsetof(scoop_telemetry_msg, records_dropped) == 108, "scoop_telemetry_msg.records_dropped offset");

#endif /* SCOOP_TOSS_MESSAGES_H */
