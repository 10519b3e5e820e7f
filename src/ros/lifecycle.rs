//! The managed-node (lifecycle) state machine of the ROS 2 design article
//! "Managed nodes", as rcl_lifecycle implements it: four primary states,
//! six transition states, the public transitions a `~/change_state` request
//! may ask for, and the result transitions a callback's outcome takes.
//! Pure logic, no DDS: the node ([`crate::ros::node`]) runs the callbacks
//! (configure builds the model, activate starts the per-sample outputs and
//! the recording, ...) and publishes what [`Lifecycle::complete`] returns on
//! `~/transition_event`.

use crate::ros::msgs::{State, Transition, TransitionDescription};

/// The primary states.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Primary {
    Unconfigured,
    Inactive,
    Active,
    Finalized,
}

impl Primary {
    pub fn id(self) -> u8 {
        match self {
            Primary::Unconfigured => State::PRIMARY_STATE_UNCONFIGURED,
            Primary::Inactive => State::PRIMARY_STATE_INACTIVE,
            Primary::Active => State::PRIMARY_STATE_ACTIVE,
            Primary::Finalized => State::PRIMARY_STATE_FINALIZED,
        }
    }

    pub fn msg(self) -> State {
        state(self.id())
    }
}

/// The transitions a user asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    Configure,
    Cleanup,
    Activate,
    Deactivate,
    Shutdown,
}

/// What a transition's callback gave (rclcpp's `CallbackReturn`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// The transition is done: on to its goal state.
    Success,
    /// Refused, nothing changed: back to the state it started from.
    Failure,
    /// Something broke half way: through `errorprocessing`.
    Error,
}

/// The label rcl_lifecycle gives a state id.
pub fn state_label(id: u8) -> &'static str {
    match id {
        State::PRIMARY_STATE_UNCONFIGURED => "unconfigured",
        State::PRIMARY_STATE_INACTIVE => "inactive",
        State::PRIMARY_STATE_ACTIVE => "active",
        State::PRIMARY_STATE_FINALIZED => "finalized",
        State::TRANSITION_STATE_CONFIGURING => "configuring",
        State::TRANSITION_STATE_CLEANINGUP => "cleaningup",
        State::TRANSITION_STATE_SHUTTINGDOWN => "shuttingdown",
        State::TRANSITION_STATE_ACTIVATING => "activating",
        State::TRANSITION_STATE_DEACTIVATING => "deactivating",
        State::TRANSITION_STATE_ERRORPROCESSING => "errorprocessing",
        _ => "unknown",
    }
}

/// The label rcl_lifecycle gives a transition id.
pub fn transition_label(id: u8) -> &'static str {
    match id {
        Transition::TRANSITION_CREATE => "create",
        Transition::TRANSITION_CONFIGURE => "configure",
        Transition::TRANSITION_CLEANUP => "cleanup",
        Transition::TRANSITION_ACTIVATE => "activate",
        Transition::TRANSITION_DEACTIVATE => "deactivate",
        Transition::TRANSITION_UNCONFIGURED_SHUTDOWN
        | Transition::TRANSITION_INACTIVE_SHUTDOWN
        | Transition::TRANSITION_ACTIVE_SHUTDOWN => "shutdown",
        Transition::TRANSITION_DESTROY => "destroy",
        id if id >= 10 && id % 10 == 0 && id <= 60 => "transition_success",
        id if id >= 10 && id % 10 == 1 && id <= 61 => "transition_failure",
        id if id >= 10 && id % 10 == 2 && id <= 62 => "transition_error",
        _ => "unknown",
    }
}

fn state(id: u8) -> State {
    State {
        id,
        label: state_label(id).to_string(),
    }
}

fn transition(id: u8) -> Transition {
    Transition {
        id,
        label: transition_label(id).to_string(),
    }
}

fn edge(t: u8, from: u8, to: u8) -> TransitionDescription {
    TransitionDescription {
        transition: transition(t),
        start_state: state(from),
        goal_state: state(to),
    }
}

/// One state-machine edge the node went along: what `~/transition_event`
/// carries (the node adds the timestamp).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Edge {
    pub transition: Transition,
    pub start_state: State,
    pub goal_state: State,
}

impl From<TransitionDescription> for Edge {
    fn from(d: TransitionDescription) -> Edge {
        Edge {
            transition: d.transition,
            start_state: d.start_state,
            goal_state: d.goal_state,
        }
    }
}

/// A transition under way: [`Lifecycle::begin`] made it, the node runs its
/// callback, [`Lifecycle::complete`] ends it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Begun {
    pub step: Step,
    /// The public transition's id (1..7).
    pub id: u8,
    /// The transition state the node is in while the callback runs.
    pub intermediate: u8,
    from: Primary,
    /// The edge into the transition state.
    pub edge: Edge,
}

/// The state machine.
#[derive(Clone, Debug)]
pub struct Lifecycle {
    state: Primary,
}

impl Default for Lifecycle {
    fn default() -> Self {
        Lifecycle {
            state: Primary::Unconfigured,
        }
    }
}

impl Lifecycle {
    pub fn state(&self) -> Primary {
        self.state
    }

    /// Every state, in rcl_lifecycle's order (`~/get_available_states`).
    pub fn available_states() -> Vec<State> {
        [0u8, 1, 2, 3, 4, 10, 11, 12, 13, 14, 15]
            .into_iter()
            .map(state)
            .collect()
    }

    /// Every edge of the machine (`~/get_transition_graph`).
    pub fn transition_graph() -> Vec<TransitionDescription> {
        use State as S;
        use Transition as T;
        vec![
            edge(
                T::TRANSITION_CONFIGURE,
                S::PRIMARY_STATE_UNCONFIGURED,
                S::TRANSITION_STATE_CONFIGURING,
            ),
            edge(
                T::TRANSITION_ON_CONFIGURE_SUCCESS,
                S::TRANSITION_STATE_CONFIGURING,
                S::PRIMARY_STATE_INACTIVE,
            ),
            edge(
                T::TRANSITION_ON_CONFIGURE_FAILURE,
                S::TRANSITION_STATE_CONFIGURING,
                S::PRIMARY_STATE_UNCONFIGURED,
            ),
            edge(
                T::TRANSITION_ON_CONFIGURE_ERROR,
                S::TRANSITION_STATE_CONFIGURING,
                S::TRANSITION_STATE_ERRORPROCESSING,
            ),
            edge(
                T::TRANSITION_CLEANUP,
                S::PRIMARY_STATE_INACTIVE,
                S::TRANSITION_STATE_CLEANINGUP,
            ),
            edge(
                T::TRANSITION_ON_CLEANUP_SUCCESS,
                S::TRANSITION_STATE_CLEANINGUP,
                S::PRIMARY_STATE_UNCONFIGURED,
            ),
            edge(
                T::TRANSITION_ON_CLEANUP_FAILURE,
                S::TRANSITION_STATE_CLEANINGUP,
                S::PRIMARY_STATE_INACTIVE,
            ),
            edge(
                T::TRANSITION_ON_CLEANUP_ERROR,
                S::TRANSITION_STATE_CLEANINGUP,
                S::TRANSITION_STATE_ERRORPROCESSING,
            ),
            edge(
                T::TRANSITION_ACTIVATE,
                S::PRIMARY_STATE_INACTIVE,
                S::TRANSITION_STATE_ACTIVATING,
            ),
            edge(
                T::TRANSITION_ON_ACTIVATE_SUCCESS,
                S::TRANSITION_STATE_ACTIVATING,
                S::PRIMARY_STATE_ACTIVE,
            ),
            edge(
                T::TRANSITION_ON_ACTIVATE_FAILURE,
                S::TRANSITION_STATE_ACTIVATING,
                S::PRIMARY_STATE_INACTIVE,
            ),
            edge(
                T::TRANSITION_ON_ACTIVATE_ERROR,
                S::TRANSITION_STATE_ACTIVATING,
                S::TRANSITION_STATE_ERRORPROCESSING,
            ),
            edge(
                T::TRANSITION_DEACTIVATE,
                S::PRIMARY_STATE_ACTIVE,
                S::TRANSITION_STATE_DEACTIVATING,
            ),
            edge(
                T::TRANSITION_ON_DEACTIVATE_SUCCESS,
                S::TRANSITION_STATE_DEACTIVATING,
                S::PRIMARY_STATE_INACTIVE,
            ),
            edge(
                T::TRANSITION_ON_DEACTIVATE_FAILURE,
                S::TRANSITION_STATE_DEACTIVATING,
                S::PRIMARY_STATE_ACTIVE,
            ),
            edge(
                T::TRANSITION_ON_DEACTIVATE_ERROR,
                S::TRANSITION_STATE_DEACTIVATING,
                S::TRANSITION_STATE_ERRORPROCESSING,
            ),
            edge(
                T::TRANSITION_UNCONFIGURED_SHUTDOWN,
                S::PRIMARY_STATE_UNCONFIGURED,
                S::TRANSITION_STATE_SHUTTINGDOWN,
            ),
            edge(
                T::TRANSITION_INACTIVE_SHUTDOWN,
                S::PRIMARY_STATE_INACTIVE,
                S::TRANSITION_STATE_SHUTTINGDOWN,
            ),
            edge(
                T::TRANSITION_ACTIVE_SHUTDOWN,
                S::PRIMARY_STATE_ACTIVE,
                S::TRANSITION_STATE_SHUTTINGDOWN,
            ),
            edge(
                T::TRANSITION_ON_SHUTDOWN_SUCCESS,
                S::TRANSITION_STATE_SHUTTINGDOWN,
                S::PRIMARY_STATE_FINALIZED,
            ),
            edge(
                T::TRANSITION_ON_SHUTDOWN_FAILURE,
                S::TRANSITION_STATE_SHUTTINGDOWN,
                S::PRIMARY_STATE_FINALIZED,
            ),
            edge(
                T::TRANSITION_ON_SHUTDOWN_ERROR,
                S::TRANSITION_STATE_SHUTTINGDOWN,
                S::TRANSITION_STATE_ERRORPROCESSING,
            ),
            edge(
                T::TRANSITION_ON_ERROR_SUCCESS,
                S::TRANSITION_STATE_ERRORPROCESSING,
                S::PRIMARY_STATE_UNCONFIGURED,
            ),
            edge(
                T::TRANSITION_ON_ERROR_FAILURE,
                S::TRANSITION_STATE_ERRORPROCESSING,
                S::PRIMARY_STATE_FINALIZED,
            ),
            edge(
                T::TRANSITION_ON_ERROR_ERROR,
                S::TRANSITION_STATE_ERRORPROCESSING,
                S::PRIMARY_STATE_FINALIZED,
            ),
        ]
    }

    /// The public transitions out of the current state
    /// (`~/get_available_transitions`).
    pub fn available_transitions(&self) -> Vec<TransitionDescription> {
        let here = self.state.id();
        Lifecycle::transition_graph()
            .into_iter()
            .filter(|d| d.start_state.id == here && d.transition.id < 10)
            .collect()
    }

    /// Starts the transition `asked` (by id, or by label when the id is 0,
    /// as rclcpp reads a `ChangeState` request), or says why it cannot run
    /// from the current state.
    pub fn begin(&self, asked: &Transition) -> Result<Begun, String> {
        let available = self.available_transitions();
        let found = if asked.id == Transition::TRANSITION_CREATE && !asked.label.is_empty() {
            available.iter().find(|d| d.transition.label == asked.label)
        } else {
            available.iter().find(|d| d.transition.id == asked.id)
        };
        let Some(d) = found else {
            let names: Vec<String> = available
                .iter()
                .map(|d| format!("{} ({})", d.transition.label, d.transition.id))
                .collect();
            let what = if asked.label.is_empty() || asked.id != 0 {
                format!("transition {} ({})", transition_label(asked.id), asked.id)
            } else {
                format!("transition {:?}", asked.label)
            };
            return Err(format!(
                "{what} is not available in state {}: available are {}",
                state_label(self.state.id()),
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            ));
        };
        let step = match d.transition.id {
            Transition::TRANSITION_CONFIGURE => Step::Configure,
            Transition::TRANSITION_CLEANUP => Step::Cleanup,
            Transition::TRANSITION_ACTIVATE => Step::Activate,
            Transition::TRANSITION_DEACTIVATE => Step::Deactivate,
            _ => Step::Shutdown,
        };
        Ok(Begun {
            step,
            id: d.transition.id,
            intermediate: d.goal_state.id,
            from: self.state,
            edge: d.clone().into(),
        })
    }

    /// Ends `begun` with its callback's `outcome` and, after an error, the
    /// error callback's (`on_error`); returns the edges taken after the one
    /// into the transition state, in order.
    pub fn complete(&mut self, begun: &Begun, outcome: Outcome, on_error: Outcome) -> Vec<Edge> {
        let base = match begun.step {
            Step::Configure => Transition::TRANSITION_ON_CONFIGURE_SUCCESS,
            Step::Cleanup => Transition::TRANSITION_ON_CLEANUP_SUCCESS,
            Step::Activate => Transition::TRANSITION_ON_ACTIVATE_SUCCESS,
            Step::Deactivate => Transition::TRANSITION_ON_DEACTIVATE_SUCCESS,
            Step::Shutdown => Transition::TRANSITION_ON_SHUTDOWN_SUCCESS,
        };
        let id = base
            + match outcome {
                Outcome::Success => 0,
                Outcome::Failure => 1,
                Outcome::Error => 2,
            };
        let graph = Lifecycle::transition_graph();
        let take = |t: u8, from: u8| -> TransitionDescription {
            graph
                .iter()
                .find(|d| d.transition.id == t && d.start_state.id == from)
                .cloned()
                .expect("every result transition is in the graph")
        };
        let first = take(id, begun.intermediate);
        let mut edges: Vec<Edge> = vec![first.clone().into()];
        let mut goal = first.goal_state.id;
        if goal == State::TRANSITION_STATE_ERRORPROCESSING {
            let t = match on_error {
                Outcome::Success => Transition::TRANSITION_ON_ERROR_SUCCESS,
                Outcome::Failure => Transition::TRANSITION_ON_ERROR_FAILURE,
                Outcome::Error => Transition::TRANSITION_ON_ERROR_ERROR,
            };
            let e = take(t, goal);
            goal = e.goal_state.id;
            edges.push(e.into());
        }
        self.state = match goal {
            State::PRIMARY_STATE_UNCONFIGURED => Primary::Unconfigured,
            State::PRIMARY_STATE_INACTIVE => Primary::Inactive,
            State::PRIMARY_STATE_ACTIVE => Primary::Active,
            State::PRIMARY_STATE_FINALIZED => Primary::Finalized,
            _ => begun.from,
        };
        edges
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn by_id(id: u8) -> Transition {
        Transition {
            id,
            label: String::new(),
        }
    }

    fn by_label(label: &str) -> Transition {
        Transition {
            id: 0,
            label: label.into(),
        }
    }

    fn run(lc: &mut Lifecycle, t: Transition, outcome: Outcome) -> Vec<Edge> {
        let b = lc.begin(&t).unwrap();
        let mut edges = vec![b.edge.clone()];
        edges.extend(lc.complete(&b, outcome, Outcome::Success));
        edges
    }

    #[test]
    fn the_managed_node_walk() {
        let mut lc = Lifecycle::default();
        assert_eq!(lc.state(), Primary::Unconfigured);
        let e = run(&mut lc, by_label("configure"), Outcome::Success);
        let ids: Vec<(u8, u8, u8)> = e
            .iter()
            .map(|e| (e.transition.id, e.start_state.id, e.goal_state.id))
            .collect();
        assert_eq!(ids, vec![(1, 1, 10), (10, 10, 2)]);
        assert_eq!(e[1].transition.label, "transition_success");
        assert_eq!(lc.state(), Primary::Inactive);
        run(&mut lc, by_id(3), Outcome::Success);
        assert_eq!(lc.state(), Primary::Active);
        run(&mut lc, by_label("deactivate"), Outcome::Success);
        assert_eq!(lc.state(), Primary::Inactive);
        run(&mut lc, by_label("cleanup"), Outcome::Success);
        assert_eq!(lc.state(), Primary::Unconfigured);
        let e = run(&mut lc, by_label("shutdown"), Outcome::Success);
        assert_eq!(
            e[0].transition.id,
            Transition::TRANSITION_UNCONFIGURED_SHUTDOWN
        );
        assert_eq!(lc.state(), Primary::Finalized);
        assert!(lc.available_transitions().is_empty());
        let err = lc.begin(&by_label("configure")).unwrap_err();
        assert!(err.contains("not available in state finalized"), "{err}");
    }

    #[test]
    fn failure_returns_to_the_start_and_error_goes_through_errorprocessing() {
        let mut lc = Lifecycle::default();
        let e = run(&mut lc, by_id(1), Outcome::Failure);
        assert_eq!(
            e[1].transition.id,
            Transition::TRANSITION_ON_CONFIGURE_FAILURE
        );
        assert_eq!(lc.state(), Primary::Unconfigured);
        run(&mut lc, by_id(1), Outcome::Success);
        run(&mut lc, by_id(3), Outcome::Failure);
        assert_eq!(lc.state(), Primary::Inactive);
        let b = lc.begin(&by_id(3)).unwrap();
        let e = lc.complete(&b, Outcome::Error, Outcome::Success);
        assert_eq!(
            e.iter().map(|e| e.goal_state.id).collect::<Vec<_>>(),
            vec![
                State::TRANSITION_STATE_ERRORPROCESSING,
                State::PRIMARY_STATE_UNCONFIGURED
            ]
        );
        assert_eq!(lc.state(), Primary::Unconfigured);
        run(&mut lc, by_id(1), Outcome::Success);
        let b = lc.begin(&by_id(6)).unwrap();
        let e = lc.complete(&b, Outcome::Error, Outcome::Failure);
        assert_eq!(
            e.last().unwrap().transition.id,
            Transition::TRANSITION_ON_ERROR_FAILURE
        );
        assert_eq!(lc.state(), Primary::Finalized);
    }

    #[test]
    fn only_the_public_transitions_of_the_state_are_available() {
        let mut lc = Lifecycle::default();
        let ids = |lc: &Lifecycle| -> Vec<u8> {
            lc.available_transitions()
                .iter()
                .map(|d| d.transition.id)
                .collect()
        };
        assert_eq!(ids(&lc), vec![1, 5]);
        let err = lc.begin(&by_id(3)).unwrap_err();
        assert!(
            err.contains("activate (3) is not available in state unconfigured")
                && err.contains("configure (1), shutdown (5)"),
            "{err}"
        );
        assert!(lc
            .begin(&by_label("dance"))
            .unwrap_err()
            .contains("\"dance\""));
        run(&mut lc, by_id(1), Outcome::Success);
        assert_eq!(ids(&lc), vec![2, 3, 6]);
        run(&mut lc, by_id(3), Outcome::Success);
        assert_eq!(ids(&lc), vec![4, 7]);
        // A shutdown asked by label from active is the active one.
        assert_eq!(lc.begin(&by_label("shutdown")).unwrap().id, 7);
    }

    #[test]
    fn the_graph_is_rcl_lifecycles() {
        let g = Lifecycle::transition_graph();
        assert_eq!(g.len(), 25);
        for d in &g {
            assert_ne!(d.transition.label, "unknown", "{d:?}");
            assert_ne!(d.start_state.label, "unknown", "{d:?}");
            assert_ne!(d.goal_state.label, "unknown", "{d:?}");
        }
        // Every transition state has a success, a failure and an error way out.
        for s in 10..=15u8 {
            let out: Vec<u8> = g
                .iter()
                .filter(|d| d.start_state.id == s)
                .map(|d| d.transition.id % 10)
                .collect();
            assert_eq!(out, vec![0, 1, 2], "state {s}");
        }
        assert_eq!(Lifecycle::available_states().len(), 11);
    }
}
