//! Service naming: every iceoryx2 service of a run lives under `flexswim/<run id>/<role>/`,
//! so parallel runs and parallel tests never meet (docs/PROTOCOL.md §2).

/// First component of every service name.
pub const SERVICE_ROOT: &str = "flexswim";

/// Environment variable through which the coordinator tells a slave executable its service
/// prefix (`flexswim/<run id>/<role>`).
pub const ENV_SERVICE_PREFIX: &str = "FLEXSWIM_SERVICE_PREFIX";

/// Environment variable with the coordinator's protocol version (informative; the binding
/// check happens in `Instantiate`).
pub const ENV_PROTOCOL_VERSION: &str = "FLEXSWIM_PROTOCOL_VERSION";

/// Environment variable naming a directory where a slave may write its own output files
/// (e.g. the fluid's VTK field snapshots every `run.field_interval` steps). It lies inside
/// the run's work directory and is published with the results; set only when
/// `run.field_interval` > 0.
pub const ENV_OUTPUT_DIR: &str = "FLEXSWIM_OUTPUT_DIR";

/// The three service names one slave uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// `<prefix>`: what [`ENV_SERVICE_PREFIX`] holds.
    pub prefix: String,
    /// `<prefix>/rpc`: request–response, `[u8]` payloads with the two user headers.
    pub rpc: String,
    /// `<prefix>/request`: event; the coordinator notifies after sending a request.
    pub request_event: String,
    /// `<prefix>/response`: event; the slave notifies after sending a response.
    pub response_event: String,
}

impl ServiceNames {
    /// Names for `role` (`"fluid"`, `"solid"`) of run `run_id`.
    pub fn new(run_id: &str, role: &str) -> ServiceNames {
        ServiceNames::from_prefix(&format!("{SERVICE_ROOT}/{run_id}/{role}"))
    }

    /// Names under an explicit prefix (as received through [`ENV_SERVICE_PREFIX`]).
    pub fn from_prefix(prefix: &str) -> ServiceNames {
        ServiceNames {
            prefix: prefix.to_string(),
            rpc: format!("{prefix}/rpc"),
            request_event: format!("{prefix}/request"),
            response_event: format!("{prefix}/response"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_carry_run_id_and_role() {
        let n = ServiceNames::new("r42", "solid");
        assert_eq!(n.rpc, "flexswim/r42/solid/rpc");
        assert_eq!(n.request_event, "flexswim/r42/solid/request");
        assert_eq!(n.response_event, "flexswim/r42/solid/response");
        assert_eq!(ServiceNames::from_prefix(&n.prefix), n);
    }
}
