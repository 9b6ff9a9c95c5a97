/* flexswim coordinator-slave protocol, version 2: the C rendering of docs/PROTOCOL.md for
 * slaves written in C or C++ against iceoryx2's bindings. The system test
 * `c_header_matches_the_rust_layout` compiles this header against the Rust layout
 * (sizes and every field offset), so the two cannot drift apart. */
#ifndef FLEXSWIM_PROTOCOL_H
#define FLEXSWIM_PROTOCOL_H

#include <stdint.h>

#define FLEXSWIM_PROTOCOL_VERSION 2u
#define FLEXSWIM_DIAGNOSTIC_SLOTS 16
#define FLEXSWIM_STATE_CHUNK_BYTES (4u << 20)

/* iceoryx2 type names of the user headers (C++: static constexpr IOX2_TYPE_NAME). */
#define FLEXSWIM_REQUEST_HEADER_TYPE_NAME "flexswim::RequestHeader"
#define FLEXSWIM_RESPONSE_HEADER_TYPE_NAME "flexswim::ResponseHeader"

/* Environment set by the coordinator. */
#define FLEXSWIM_ENV_SERVICE_PREFIX "FLEXSWIM_SERVICE_PREFIX"
#define FLEXSWIM_ENV_PROTOCOL_VERSION "FLEXSWIM_PROTOCOL_VERSION"
#define FLEXSWIM_ENV_OUTPUT_DIR "FLEXSWIM_OUTPUT_DIR"

enum flexswim_kind {
    FLEXSWIM_INSTANTIATE = 1,
    FLEXSWIM_SET_UP = 2,
    FLEXSWIM_DO_STEP = 3,
    FLEXSWIM_GET_STATE = 4,
    FLEXSWIM_SET_STATE = 5,
    FLEXSWIM_TERMINATE = 6,
    /* Version 2: payload 3 doubles dv; every velocity the slave holds becomes v - dv,
     * positions unchanged (docs/PROTOCOL.md section 4.4). Refuse with FLEXSWIM_BAD_INPUT if
     * the model cannot. */
    FLEXSWIM_SHIFT_FRAME = 7
};

enum flexswim_status {
    FLEXSWIM_OK = 0,
    FLEXSWIM_BAD_INPUT = 1,
    FLEXSWIM_LIFECYCLE = 2,
    FLEXSWIM_VERSION = 3,
    FLEXSWIM_NUMERICAL = 4,
    FLEXSWIM_STATE = 5,
    FLEXSWIM_MALFORMED = 6
};

/* Request user header, 48 bytes (docs/PROTOCOL.md section 3). */
typedef struct flexswim_request_header {
    uint32_t protocol_version;
    uint32_t kind;
    uint64_t step;
    double time;
    uint64_t offset;
    uint64_t total_len;
    uint32_t node_count;
    uint32_t triangle_count;
} flexswim_request_header;

/* Response user header, 184 bytes (docs/PROTOCOL.md section 3). */
typedef struct flexswim_response_header {
    uint32_t protocol_version;
    uint32_t kind;
    uint32_t status;
    uint32_t substeps;
    uint64_t step;
    uint64_t offset;
    uint64_t total_len;
    uint64_t compute_ns;
    uint32_t node_count;
    uint32_t triangle_count;
    double diagnostics[FLEXSWIM_DIAGNOSTIC_SLOTS];
} flexswim_response_header;

/* One node of the surface state in DoStep and in the set-up mesh blob. */
typedef struct flexswim_node_state {
    double position[3];
    double velocity[3];
} flexswim_node_state;

#endif
