//! The slave side of the iceoryx2 transport: the loop any slave executable runs to serve one
//! [`Slave`] to the coordinator (docs/PROTOCOL.md §6). The coordinator creates the services
//! before it starts the slave; the slave opens them, announces itself with one notification
//! on the response event, then answers requests until `Terminate`.
//!
//! Waiting is a `WaitSet` on the request event with a timeout, never a spin. On each timeout
//! the loop checks that the coordinator still exists (its parent process id is unchanged) and
//! exits if it does not, so a killed coordinator leaves no orphaned slaves.

use super::codec::{decode_f64s, decode_mesh, encode_f64s, encode_mesh, STATE_CHUNK_BYTES};
use super::lifecycle::LifecycleState;
use super::messages::{MessageKind, RequestHeader, ResponseHeader, Status, PROTOCOL_VERSION};
use super::naming::{ServiceNames, ENV_SERVICE_PREFIX};
use crate::slave::{Role, Slave, SlaveError, StepInput, StepOutput, SurfaceMesh};
use crate::Spec;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

/// How a slave executable serves.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Service prefix `flexswim/<run id>/<role>` (from [`ENV_SERVICE_PREFIX`]).
    pub prefix: String,
    /// The side this executable plays.
    pub role: Role,
    /// The protocol version announced. Always [`PROTOCOL_VERSION`] except in test doubles
    /// that check the coordinator refuses another one.
    pub protocol_version: u32,
    /// How often the loop wakes without a request to check the coordinator is alive.
    pub liveness_check: Duration,
}

impl ServeOptions {
    /// Options from the environment the coordinator sets.
    pub fn from_env(role: Role) -> Result<ServeOptions, ServeError> {
        let prefix = std::env::var(ENV_SERVICE_PREFIX).map_err(|_| ServeError::NoPrefix)?;
        Ok(ServeOptions {
            prefix,
            role,
            protocol_version: PROTOCOL_VERSION,
            liveness_check: Duration::from_millis(500),
        })
    }
}

/// Why serving stopped before `Terminate`.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The executable was not started by a coordinator.
    #[error(
        "{ENV_SERVICE_PREFIX} is not set: this executable serves a coordinator, which sets it"
    )]
    NoPrefix,
    /// An iceoryx2 call failed.
    #[error("iceoryx2: {what}: {detail}")]
    Ipc {
        /// Which call.
        what: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// The coordinator went away without terminating this slave.
    #[error("the coordinator (parent process) is gone; exiting")]
    Orphaned,
}

impl crate::exit::Classified for ServeError {
    /// Started by hand rather than by a coordinator: the caller's mistake.
    fn is_bad_input(&self) -> bool {
        matches!(self, ServeError::NoPrefix)
    }
}

fn ipc<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> ServeError {
    move |e| ServeError::Ipc {
        what,
        detail: format!("{e:?}"),
    }
}

/// Serves the slave built by `factory` with options from the environment.
pub fn serve_from_env<S, F>(role: Role, factory: F) -> Result<(), ServeError>
where
    S: Slave,
    F: FnOnce(&Spec) -> Result<S, SlaveError>,
{
    serve(&ServeOptions::from_env(role)?, factory)
}

/// What one request produced: the header fields to send and the payload bytes.
struct Reply {
    status: Status,
    header: ResponseHeader,
}

/// The model and what the loop remembers between requests.
struct Served<S, F> {
    role: Role,
    version: u32,
    state: LifecycleState,
    factory: Option<F>,
    slave: Option<S>,
    node_count: usize,
    input: Vec<f64>,
    output: StepOutput,
    state_out: Vec<u8>,
    state_in: Vec<u8>,
}

/// Serves one slave until `Terminate` (Ok) or a failure of the transport.
pub fn serve<S, F>(options: &ServeOptions, factory: F) -> Result<(), ServeError>
where
    S: Slave,
    F: FnOnce(&Spec) -> Result<S, SlaveError>,
{
    // iceoryx2 warns that it runs without a config file; only errors matter here.
    set_log_level_from_env_or(LogLevel::Error);
    let names = ServiceNames::from_prefix(&options.prefix);
    let parent = std::os::unix::process::parent_id();
    let node_name =
        NodeName::new(&format!("flexswim-{}", options.role.name())).map_err(ipc("node name"))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ipc("create node"))?;
    let service_name = |s: &str| ServiceName::new(s).map_err(ipc("service name"));
    let rpc = node
        .service_builder(&service_name(&names.rpc)?)
        .request_response::<[u8], [u8]>()
        .request_user_header::<RequestHeader>()
        .response_user_header::<ResponseHeader>()
        .open()
        .map_err(ipc("open rpc service"))?;
    let server = rpc
        .server_builder()
        .initial_max_slice_len(1 << 16)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(ipc("create server"))?;
    let request_event = node
        .service_builder(&service_name(&names.request_event)?)
        .event()
        .open()
        .map_err(ipc("open request event"))?;
    let listener = request_event
        .listener_builder()
        .create()
        .map_err(ipc("create listener"))?;
    let response_event = node
        .service_builder(&service_name(&names.response_event)?)
        .event()
        .open()
        .map_err(ipc("open response event"))?;
    let notifier = response_event
        .notifier_builder()
        .create()
        .map_err(ipc("create notifier"))?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ipc("create waitset"))?;
    let _guard = waitset
        .attach_notification(&listener)
        .map_err(ipc("attach listener"))?;

    // Ready: the server port exists, so a request sent from now on reaches it.
    notifier.notify().map_err(ipc("notify ready"))?;

    let mut served = Served {
        role: options.role,
        version: options.protocol_version,
        state: LifecycleState::Started,
        factory: Some(factory),
        slave: None,
        node_count: 0,
        input: Vec::new(),
        output: StepOutput::zeros(0),
        state_out: Vec::new(),
        state_in: Vec::new(),
    };
    let mut payload = Vec::new();
    loop {
        waitset
            .wait_and_process_once_with_timeout(
                |_| {
                    // Drain so the WaitSet does not wake again for the same notifications.
                    let _ = listener.try_wait(|_| {});
                    CallbackProgression::Continue
                },
                options.liveness_check,
            )
            .map_err(ipc("wait"))?;
        while let Some(request) = server.receive().map_err(ipc("receive request"))? {
            let started = Instant::now();
            payload.clear();
            let mut reply = served.handle(request.user_header(), request.payload(), &mut payload);
            reply.header.compute_ns = started.elapsed().as_nanos() as u64;
            reply.header.status = reply.status as u32;
            let response = request
                .loan_slice_uninit(payload.len())
                .map_err(ipc("loan response"))?;
            let mut response = response.write_from_slice(&payload);
            *response.user_header_mut() = reply.header;
            response.send().map_err(ipc("send response"))?;
            notifier.notify().map_err(ipc("notify response"))?;
        }
        if served.state == LifecycleState::Terminated {
            return Ok(());
        }
        if std::os::unix::process::parent_id() != parent {
            return Err(ServeError::Orphaned);
        }
    }
}

impl<S, F> Served<S, F>
where
    S: Slave,
    F: FnOnce(&Spec) -> Result<S, SlaveError>,
{
    fn handle(&mut self, header: &RequestHeader, body: &[u8], out: &mut Vec<u8>) -> Reply {
        let mut reply = Reply {
            status: Status::Ok,
            header: ResponseHeader {
                protocol_version: self.version,
                kind: header.kind,
                ..ResponseHeader::default()
            },
        };
        let Some(kind) = MessageKind::from_u32(header.kind) else {
            return fail(
                reply,
                Status::Malformed,
                format!("unknown kind {}", header.kind),
                out,
            );
        };
        if header.protocol_version != self.version {
            let msg = format!(
                "{} speaks protocol version {}, the coordinator {}",
                self.role, self.version, header.protocol_version
            );
            return fail(reply, Status::Version, msg, out);
        }
        let next = match self.state.after(kind) {
            Ok(next) => next,
            Err(e) => return fail(reply, Status::Lifecycle, e.to_string(), out),
        };
        let result = match kind {
            MessageKind::Instantiate => self.instantiate(body),
            MessageKind::SetUp => self.set_up(header, body, &mut reply.header, out),
            MessageKind::DoStep => self.do_step(header, body, &mut reply.header, out),
            MessageKind::GetState => self.get_state(header, &mut reply.header, out),
            MessageKind::SetState => self.set_state(header, body),
            MessageKind::Terminate => self.slave.as_mut().map_or(Ok(()), |s| s.terminate()),
            MessageKind::ShiftFrame => self.shift_frame(header, body),
        };
        match result {
            Ok(()) => {
                self.state = next;
                reply
            }
            Err(e) => {
                out.clear();
                let status = status_of(&e);
                if kind == MessageKind::Terminate {
                    self.state = LifecycleState::Terminated;
                }
                fail(reply, status, e.to_string(), out)
            }
        }
    }

    fn slave(&mut self) -> &mut S {
        self.slave
            .as_mut()
            .expect("the lifecycle check admits this request only after instantiation")
    }

    fn instantiate(&mut self, body: &[u8]) -> Result<(), SlaveError> {
        let text = std::str::from_utf8(body)
            .map_err(|e| SlaveError::BadInput(format!("the spec is not UTF-8: {e}")))?;
        let spec = Spec::from_toml_str(text, "spec sent by the coordinator", &[])?;
        // The lifecycle admits Instantiate until one succeeds; a factory that failed is gone,
        // so a repeated Instantiate is refused rather than trusted to find one.
        let factory = self.factory.take().ok_or_else(|| {
            SlaveError::BadInput(format!(
                "the {} already failed to instantiate; start a new slave",
                self.role
            ))
        })?;
        self.slave = Some(factory(&spec)?);
        Ok(())
    }

    fn set_up(
        &mut self,
        header: &RequestHeader,
        body: &[u8],
        reply: &mut ResponseHeader,
        out: &mut Vec<u8>,
    ) -> Result<(), SlaveError> {
        let mesh = if header.node_count > 0 {
            let (triangles, initial) = decode_mesh(body, header.node_count, header.triangle_count)
                .map_err(|e| SlaveError::BadSetUp(e.to_string()))?;
            Some(SurfaceMesh { triangles, initial })
        } else {
            None
        };
        let answer = self.slave().set_up(mesh.as_ref())?;
        reply.substeps = answer.substeps;
        self.node_count = match (&mesh, &answer.mesh) {
            (_, Some(m)) => {
                m.check()?;
                reply.node_count = m.node_count() as u32;
                reply.triangle_count = m.triangles.len() as u32;
                encode_mesh(&m.triangles, &m.initial, out);
                m.node_count()
            }
            (Some(m), None) => m.node_count(),
            (None, None) => {
                return Err(SlaveError::BadSetUp(format!(
                    "the {} received no mesh and defined none",
                    self.role
                )))
            }
        };
        self.input = vec![0.0; self.node_count * self.role.input_per_node()];
        self.output = StepOutput::zeros(self.node_count * self.role.output_per_node());
        Ok(())
    }

    fn do_step(
        &mut self,
        header: &RequestHeader,
        body: &[u8],
        reply: &mut ResponseHeader,
        out: &mut Vec<u8>,
    ) -> Result<(), SlaveError> {
        let mut input = std::mem::take(&mut self.input);
        let mut output = std::mem::replace(&mut self.output, StepOutput::zeros(0));
        let result = decode_f64s("step input", body, &mut input)
            .map_err(|e| SlaveError::Remote(e.to_string()))
            .and_then(|()| {
                self.slave().do_step(
                    StepInput {
                        step: header.step,
                        time: header.time,
                        data: &input,
                    },
                    &mut output,
                )
            });
        if result.is_ok() {
            reply.step = header.step;
            reply.substeps = output.substeps;
            reply.diagnostics = output.diagnostics;
            encode_f64s(&output.data, out);
        }
        self.input = input;
        self.output = output;
        result
    }

    fn shift_frame(&mut self, header: &RequestHeader, body: &[u8]) -> Result<(), SlaveError> {
        let mut dv = [0.0; 3];
        decode_f64s("frame shift", body, &mut dv).map_err(|e| SlaveError::Remote(e.to_string()))?;
        self.slave().shift_frame(header.step, dv)
    }

    fn get_state(
        &mut self,
        header: &RequestHeader,
        reply: &mut ResponseHeader,
        out: &mut Vec<u8>,
    ) -> Result<(), SlaveError> {
        if header.offset == 0 {
            self.state_out = self.slave().get_state()?;
        }
        let start = header.offset as usize;
        if start > self.state_out.len() {
            return Err(SlaveError::State(format!(
                "offset {start} is beyond the state's {} bytes",
                self.state_out.len()
            )));
        }
        let end = (start + STATE_CHUNK_BYTES).min(self.state_out.len());
        out.extend_from_slice(&self.state_out[start..end]);
        reply.offset = header.offset;
        reply.total_len = self.state_out.len() as u64;
        if end == self.state_out.len() {
            self.state_out = Vec::new();
        }
        Ok(())
    }

    fn set_state(&mut self, header: &RequestHeader, body: &[u8]) -> Result<(), SlaveError> {
        if header.offset == 0 {
            self.state_in.clear();
            // The announced length is the peer's word: reserve at most 256 MiB up front (the
            // buffer grows past that as chunks arrive), so a wrong header cannot ask for an
            // allocation of any size.
            self.state_in
                .reserve(header.total_len.min(256 << 20) as usize);
        }
        if header.offset as usize != self.state_in.len() {
            return Err(SlaveError::State(format!(
                "chunk at offset {} but {} bytes received so far",
                header.offset,
                self.state_in.len()
            )));
        }
        self.state_in.extend_from_slice(body);
        if self.state_in.len() as u64 > header.total_len {
            return Err(SlaveError::State(format!(
                "received {} bytes of a {}-byte state",
                self.state_in.len(),
                header.total_len
            )));
        }
        if self.state_in.len() as u64 == header.total_len {
            let blob = std::mem::take(&mut self.state_in);
            self.slave().set_state(&blob)?;
        }
        Ok(())
    }
}

fn fail(mut reply: Reply, status: Status, message: String, out: &mut Vec<u8>) -> Reply {
    out.clear();
    out.extend_from_slice(message.as_bytes());
    reply.status = status;
    reply
}

/// The wire status of a slave's error.
pub fn status_of(e: &SlaveError) -> Status {
    match e {
        SlaveError::Spec(_) | SlaveError::BadInput(_) | SlaveError::BadSetUp(_) => Status::BadInput,
        SlaveError::Lifecycle(_) => Status::Lifecycle,
        SlaveError::Version { .. } => Status::Version,
        SlaveError::Numerical { .. } => Status::Numerical,
        SlaveError::State(_) => Status::State,
        SlaveError::Length { .. } | SlaveError::Transport(_) | SlaveError::Remote(_) => {
            Status::Malformed
        }
    }
}

#[cfg(test)]
mod tests {
    //! Hostile input on a slave's service: any sequence of requests with any header fields
    //! and payload (wrong kind, wrong size, wrong lifecycle order, absurd lengths and
    //! offsets) is answered with a status, never a panic or an unbounded allocation.

    use super::*;
    use crate::slave::SetUpReply;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    /// Cases per property: 10⁵ in CI (fixed seed), more with `FLEXSWIM_FUZZ_CASES`.
    fn config() -> Config {
        let cases = crate::fuzz_cases();
        Config {
            cases,
            rng_seed: RngSeed::Fixed(0x666c_6578),
            failure_persistence: None,
            ..Config::default()
        }
    }

    /// A solid with a 3-node mesh whose factory refuses specs of more than 10 periods.
    struct Tiny(Vec<u8>);

    impl Slave for Tiny {
        fn role(&self) -> Role {
            Role::Solid
        }
        fn set_up(&mut self, _: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
            Ok(SetUpReply {
                mesh: Some(SurfaceMesh {
                    triangles: vec![[0, 1, 2]],
                    initial: vec![0.5; 18],
                }),
                substeps: 1,
            })
        }
        fn do_step(
            &mut self,
            input: StepInput<'_>,
            output: &mut StepOutput,
        ) -> Result<(), SlaveError> {
            Role::Solid.check_step_lengths(3, &input, output)?;
            output.data.fill(input.time);
            output.substeps = 1;
            Ok(())
        }
        fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
            Ok(self.0.clone())
        }
        fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
            self.0 = state.to_vec();
            Ok(())
        }
        fn terminate(&mut self) -> Result<(), SlaveError> {
            Ok(())
        }
    }

    type Factory = fn(&Spec) -> Result<Tiny, SlaveError>;

    fn tiny(spec: &Spec) -> Result<Tiny, SlaveError> {
        if spec.run.periods > 10.0 {
            return Err(SlaveError::BadInput("too long".into()));
        }
        Ok(Tiny(vec![7; 100]))
    }

    fn served() -> Served<Tiny, Factory> {
        Served {
            role: Role::Solid,
            version: PROTOCOL_VERSION,
            state: LifecycleState::Started,
            factory: Some(tiny as Factory),
            slave: None,
            node_count: 0,
            input: Vec::new(),
            output: StepOutput::zeros(0),
            state_out: Vec::new(),
            state_in: Vec::new(),
        }
    }

    /// A request: mostly plausible fields (so deep paths are reached), sometimes anything.
    fn request() -> impl Strategy<Value = (RequestHeader, Vec<u8>)> {
        let kind = prop_oneof![8 => 1u32..=7, 1 => any::<u32>()];
        let version = prop_oneof![8 => Just(PROTOCOL_VERSION), 1 => any::<u32>()];
        let small = prop_oneof![4 => 0u64..4, 1 => any::<u64>()];
        let count = prop_oneof![4 => 0u32..5, 1 => any::<u32>()];
        let spec = prop_oneof![
            Just(b"[run]\nperiods = 2.0\n".to_vec()),
            Just(b"[run]\nperiods = 20.0\n".to_vec()),
            Just(vec![0xff, 0xfe]),
        ];
        let payload = prop_oneof![
            4 => proptest::collection::vec(any::<u8>(), 0..64),
            2 => (0usize..4).prop_map(|n| vec![0u8; 72 * n]),
            1 => spec,
        ];
        (
            kind,
            version,
            small.clone(),
            small,
            count.clone(),
            count,
            payload,
        )
            .prop_map(
                |(kind, protocol_version, step, offset, node_count, triangle_count, payload)| {
                    let header = RequestHeader {
                        protocol_version,
                        kind,
                        step,
                        time: step as f64,
                        offset,
                        total_len: offset.wrapping_mul(3) ^ (payload.len() as u64),
                        node_count,
                        triangle_count,
                    };
                    (header, payload)
                },
            )
    }

    proptest! {
        #![proptest_config(config())]
        #[test]
        fn requests_of_any_kind_and_size_are_answered(
            requests in proptest::collection::vec(request(), 1..8)
        ) {
            let mut s = served();
            let mut out = Vec::new();
            for (header, payload) in &requests {
                out.clear();
                let reply = s.handle(header, payload, &mut out);
                prop_assert_eq!(reply.header.kind, header.kind);
                if reply.status != Status::Ok {
                    prop_assert!(!out.is_empty(), "an error carries its message");
                }
                if s.state == LifecycleState::Terminated {
                    break;
                }
            }
        }
    }
}
