//! The in-process transport: the model lives in its own thread and is driven over channels.
//! Buffers travel to the thread and back, so a step allocates nothing; values are moved, not
//! converted, so results equal the iceoryx2 transport's bit for bit.

use super::SlaveLink;
use shared::slave::{
    Role, SetUpReply, Slave, SlaveError, SlaveFactory, StepInput, StepOutput, SurfaceMesh,
};
use shared::Spec;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

enum Call {
    SetUp(Option<SurfaceMesh>),
    Step {
        step: u64,
        time: f64,
        input: Vec<f64>,
        output: StepOutput,
    },
    GetState,
    SetState(Vec<u8>),
    ShiftFrame(u64, [f64; 3]),
    Terminate,
}

enum Answer {
    SetUp(Result<SetUpReply, SlaveError>),
    Step {
        input: Vec<f64>,
        output: StepOutput,
        result: Result<(), SlaveError>,
    },
    State(Result<Vec<u8>, SlaveError>),
    Done(Result<(), SlaveError>),
}

/// A slave running in a thread of this process.
pub struct ThreadSlave {
    role: Role,
    calls: Sender<Call>,
    answers: Receiver<(Answer, Duration)>,
    thread: Option<JoinHandle<()>>,
    input: Vec<f64>,
    last_compute: Duration,
}

impl ThreadSlave {
    /// Starts a thread, instantiates the model there with `factory(spec)` and returns once it
    /// exists (or why it could not be built).
    pub fn instantiate<S: Slave + 'static>(
        role: Role,
        spec: &Spec,
        factory: SlaveFactory<S>,
    ) -> Result<ThreadSlave, SlaveError> {
        let (call_tx, call_rx) = channel::<Call>();
        let (answer_tx, answer_rx) = channel::<(Answer, Duration)>();
        let spec = spec.clone();
        let thread = std::thread::Builder::new()
            .name(format!("{role}-slave"))
            .spawn(move || serve(spec, factory, call_rx, answer_tx))
            .map_err(|e| SlaveError::Transport(format!("cannot start the {role} thread: {e}")))?;
        let mut slave = ThreadSlave {
            role,
            calls: call_tx,
            answers: answer_rx,
            thread: Some(thread),
            input: Vec::new(),
            last_compute: Duration::ZERO,
        };
        match slave.receive()? {
            Answer::Done(r) => r?,
            _ => return Err(slave.confused()),
        }
        Ok(slave)
    }

    fn send(&mut self, call: Call) -> Result<Answer, SlaveError> {
        self.calls
            .send(call)
            .map_err(|_| SlaveError::Transport(format!("the {} thread has ended", self.role)))?;
        self.receive()
    }

    fn receive(&mut self) -> Result<Answer, SlaveError> {
        let (answer, compute) = self.answers.recv().map_err(|_| {
            SlaveError::Transport(format!("the {} thread ended (panicked?)", self.role))
        })?;
        self.last_compute = compute;
        Ok(answer)
    }

    fn confused(&self) -> SlaveError {
        SlaveError::Transport(format!("the {} thread answered out of order", self.role))
    }
}

fn serve<S: Slave>(
    spec: Spec,
    factory: SlaveFactory<S>,
    calls: Receiver<Call>,
    answers: Sender<(Answer, Duration)>,
) {
    let started = Instant::now();
    let mut slave = match factory(&spec) {
        Ok(s) => {
            let _ = answers.send((Answer::Done(Ok(())), started.elapsed()));
            s
        }
        Err(e) => {
            let _ = answers.send((Answer::Done(Err(e)), started.elapsed()));
            return;
        }
    };
    while let Ok(call) = calls.recv() {
        let started = Instant::now();
        let (answer, last) = match call {
            Call::SetUp(mesh) => (Answer::SetUp(slave.set_up(mesh.as_ref())), false),
            Call::Step {
                step,
                time,
                input,
                mut output,
            } => {
                let result = slave.do_step(
                    StepInput {
                        step,
                        time,
                        data: &input,
                    },
                    &mut output,
                );
                (
                    Answer::Step {
                        input,
                        output,
                        result,
                    },
                    false,
                )
            }
            Call::GetState => (Answer::State(slave.get_state()), false),
            Call::SetState(bytes) => (Answer::Done(slave.set_state(&bytes)), false),
            Call::ShiftFrame(steps, dv) => (Answer::Done(slave.shift_frame(steps, dv)), false),
            Call::Terminate => (Answer::Done(slave.terminate()), true),
        };
        if answers.send((answer, started.elapsed())).is_err() || last {
            return;
        }
    }
}

impl Slave for ThreadSlave {
    fn role(&self) -> Role {
        self.role
    }

    fn set_up(&mut self, mesh: Option<&SurfaceMesh>) -> Result<SetUpReply, SlaveError> {
        match self.send(Call::SetUp(mesh.cloned()))? {
            Answer::SetUp(r) => r,
            _ => Err(self.confused()),
        }
    }

    fn do_step(&mut self, input: StepInput<'_>, output: &mut StepOutput) -> Result<(), SlaveError> {
        let mut buffer = std::mem::take(&mut self.input);
        buffer.clear();
        buffer.extend_from_slice(input.data);
        let out = std::mem::replace(output, StepOutput::zeros(0));
        match self.send(Call::Step {
            step: input.step,
            time: input.time,
            input: buffer,
            output: out,
        })? {
            Answer::Step {
                input,
                output: out,
                result,
            } => {
                self.input = input;
                *output = out;
                result
            }
            _ => Err(self.confused()),
        }
    }

    fn get_state(&mut self) -> Result<Vec<u8>, SlaveError> {
        match self.send(Call::GetState)? {
            Answer::State(r) => r,
            _ => Err(self.confused()),
        }
    }

    fn set_state(&mut self, state: &[u8]) -> Result<(), SlaveError> {
        match self.send(Call::SetState(state.to_vec()))? {
            Answer::Done(r) => r,
            _ => Err(self.confused()),
        }
    }

    fn shift_frame(&mut self, steps_done: u64, dv: [f64; 3]) -> Result<(), SlaveError> {
        match self.send(Call::ShiftFrame(steps_done, dv))? {
            Answer::Done(r) => r,
            _ => Err(self.confused()),
        }
    }

    fn terminate(&mut self) -> Result<(), SlaveError> {
        let result = match self.send(Call::Terminate)? {
            Answer::Done(r) => r,
            _ => Err(self.confused()),
        };
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        result
    }
}

impl SlaveLink for ThreadSlave {
    fn last_compute(&self) -> Duration {
        self.last_compute
    }

    /// A thread cannot be killed; closing its channel ends it after its current call.
    fn abort(&mut self) {
        let (dead, _) = channel();
        self.calls = dead;
        self.thread.take();
    }
}
