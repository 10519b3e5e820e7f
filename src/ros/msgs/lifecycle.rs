//! `lifecycle_msgs`: the managed node's messages and services (texts from
//! the installed Kilted wheel `ros-lifecycle-msgs`).

use serde::{Deserialize, Serialize};

use super::*;

/// `lifecycle_msgs/msg/State` as installed by the ROS 2 Kilted wheel `ros-lifecycle-msgs`.
pub const STATE_MSG: &str = r#"# Primary state definitions as depicted in:
# http://design.ros2.org/articles/node_lifecycle.html

# These are the primary states. State changes can only be requested when the
# node is in one of these states.

# Indicates state has not yet been set.
uint8 PRIMARY_STATE_UNKNOWN = 0

# This is the life cycle state the node is in immediately after being
# instantiated.
uint8 PRIMARY_STATE_UNCONFIGURED = 1

# This state represents a node that is not currently performing any processing.
uint8 PRIMARY_STATE_INACTIVE = 2

# This is the main state of the node's life cycle. While in this state, the node
# performs any processing, responds to service requests, reads and processes
# data, produces output, etc.
uint8 PRIMARY_STATE_ACTIVE = 3

# The finalized state is the state in which the node ends immediately before
# being destroyed.
uint8 PRIMARY_STATE_FINALIZED = 4

# Temporary intermediate states. When a transition is requested, the node
# changes its state into one of these states.

# In this transition state the node's onConfigure callback will be called to
# allow the node to load its configuration and conduct any required setup.
uint8 TRANSITION_STATE_CONFIGURING = 10

# In this transition state the node's callback onCleanup will be called to clear
# all state and return the node to a functionally equivalent state as when
# first created.
uint8 TRANSITION_STATE_CLEANINGUP = 11

# In this transition state the callback onShutdown will be executed to do any
# cleanup necessary before destruction.
uint8 TRANSITION_STATE_SHUTTINGDOWN = 12

# In this transition state the callback onActivate will be executed to do any
# final preparations to start executing.
uint8 TRANSITION_STATE_ACTIVATING = 13

# In this transition state the callback onDeactivate will be executed to do any
# cleanup to start executing, and reverse the onActivate changes.
uint8 TRANSITION_STATE_DEACTIVATING = 14

# This transition state is where any error may be cleaned up.
uint8 TRANSITION_STATE_ERRORPROCESSING = 15

# The state id value from the above definitions.
uint8 id

# A text label of the state.
string label
"#;

/// `lifecycle_msgs/msg/Transition` as installed by the ROS 2 Kilted wheel `ros-lifecycle-msgs`.
pub const TRANSITION_MSG: &str = r#"# Default values for transitions as described in:
# http://design.ros2.org/articles/node_lifecycle.html

# Reserved [0-9], publicly available transitions.
# When a node is in one of these primary states, these transitions can be
# invoked.

# This transition will instantiate the node, but will not run any code beyond
# the constructor.
uint8 TRANSITION_CREATE = 0

# The node's onConfigure callback will be called to allow the node to load its
# configuration and conduct any required setup.
uint8 TRANSITION_CONFIGURE = 1

# The node's callback onCleanup will be called in this transition to allow the
# node to load its configuration and conduct any required setup.
uint8 TRANSITION_CLEANUP = 2

# The node's callback onActivate will be executed to do any final preparations
# to start executing.
uint8 TRANSITION_ACTIVATE = 3

# The node's callback onDeactivate will be executed to do any cleanup to start
# executing, and reverse the onActivate changes.
uint8 TRANSITION_DEACTIVATE = 4

# This signals shutdown during an unconfigured state, the node's callback
# onShutdown will be executed to do any cleanup necessary before destruction.
uint8 TRANSITION_UNCONFIGURED_SHUTDOWN  = 5

# This signals shutdown during an inactive state, the node's callback onShutdown
# will be executed to do any cleanup necessary before destruction.
uint8 TRANSITION_INACTIVE_SHUTDOWN = 6

# This signals shutdown during an active state, the node's callback onShutdown
# will be executed to do any cleanup necessary before destruction.
uint8 TRANSITION_ACTIVE_SHUTDOWN = 7

# This transition will simply cause the deallocation of the node.
uint8 TRANSITION_DESTROY = 8

# Reserved [10-69], private transitions
# These transitions are not publicly available and cannot be invoked by a user.
# The following transitions are implicitly invoked based on the callback
# feedback of the intermediate transition states.
uint8 TRANSITION_ON_CONFIGURE_SUCCESS = 10
uint8 TRANSITION_ON_CONFIGURE_FAILURE = 11
uint8 TRANSITION_ON_CONFIGURE_ERROR = 12

uint8 TRANSITION_ON_CLEANUP_SUCCESS = 20
uint8 TRANSITION_ON_CLEANUP_FAILURE = 21
uint8 TRANSITION_ON_CLEANUP_ERROR = 22

uint8 TRANSITION_ON_ACTIVATE_SUCCESS = 30
uint8 TRANSITION_ON_ACTIVATE_FAILURE = 31
uint8 TRANSITION_ON_ACTIVATE_ERROR = 32

uint8 TRANSITION_ON_DEACTIVATE_SUCCESS = 40
uint8 TRANSITION_ON_DEACTIVATE_FAILURE = 41
uint8 TRANSITION_ON_DEACTIVATE_ERROR = 42

uint8 TRANSITION_ON_SHUTDOWN_SUCCESS = 50
uint8 TRANSITION_ON_SHUTDOWN_FAILURE = 51
uint8 TRANSITION_ON_SHUTDOWN_ERROR = 52

uint8 TRANSITION_ON_ERROR_SUCCESS = 60
uint8 TRANSITION_ON_ERROR_FAILURE = 61
uint8 TRANSITION_ON_ERROR_ERROR = 62

# Reserved [90-99]. Transition callback success values.
# These return values ought to be set as a return value for each callback.
# Depending on which return value, the transition will be executed correctly or
# fallback/error callbacks will be triggered.

# The transition callback successfully performed its required functionality.
uint8 TRANSITION_CALLBACK_SUCCESS = 97

# The transition callback failed to perform its required functionality.
uint8 TRANSITION_CALLBACK_FAILURE = 98

# The transition callback encountered an error that requires special cleanup, if
# possible.
uint8 TRANSITION_CALLBACK_ERROR = 99

##
## Fields
##

# The transition id from above definitions.
uint8 id

# A text label of the transition.
string label
"#;

/// `lifecycle_msgs/msg/TransitionDescription` as installed by the ROS 2 Kilted wheel `ros-lifecycle-msgs`.
pub const TRANSITION_DESCRIPTION_MSG: &str = r#"# The transition id and label of this description.
Transition transition

# The current state from which this transition transitions.
State start_state

# The desired target state of this transition.
State goal_state
"#;

/// `lifecycle_msgs/msg/TransitionEvent` as installed by the ROS 2 Kilted wheel `ros-lifecycle-msgs`.
pub const TRANSITION_EVENT_MSG: &str = r#"# The time point at which this event occurred.
uint64 timestamp

# The id and label of this transition event.
Transition transition

# The starting state from which this event transitioned.
State start_state

# The end state of this transition event.
State goal_state
"#;

/// `lifecycle_msgs/srv/ChangeState` as installed by the ROS 2 Kilted wheel `ros-lifecycle-msgs`.
pub const CHANGE_STATE_SRV: &str = r#"# The requested transition.
#
# This change state service will fail if the transition is not possible.
Transition transition
---

# Indicates whether the service was able to initiate the state transition
bool success
"#;

/// `lifecycle_msgs/srv/GetState` as installed by the ROS 2 Kilted wheel `ros-lifecycle-msgs`.
pub const GET_STATE_SRV: &str = r#"---
# The current state-machine state of the node.
State current_state
"#;

/// `lifecycle_msgs/srv/GetAvailableStates` as installed by the ROS 2 Kilted wheel `ros-lifecycle-msgs`.
pub const GET_AVAILABLE_STATES_SRV: &str = r#"---
# Array of possible states that can be transitioned to.
State[] available_states
"#;

/// `lifecycle_msgs/srv/GetAvailableTransitions` as installed by the ROS 2 Kilted wheel `ros-lifecycle-msgs`.
pub const GET_AVAILABLE_TRANSITIONS_SRV: &str = r#"---
# An array of the possible start_state-goal_state transitions
TransitionDescription[] available_transitions
"#;

/// `lifecycle_msgs/msg/State`: a state of the managed-node state machine.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct State {
    pub id: u8,
    pub label: String,
}
ros_message!(State, "lifecycle_msgs/msg/State", STATE_MSG, [id: "uint8", label: "string"],
    ["uint8", "PRIMARY_STATE_UNKNOWN", "0";
     "uint8", "PRIMARY_STATE_UNCONFIGURED", "1";
     "uint8", "PRIMARY_STATE_INACTIVE", "2";
     "uint8", "PRIMARY_STATE_ACTIVE", "3";
     "uint8", "PRIMARY_STATE_FINALIZED", "4";
     "uint8", "TRANSITION_STATE_CONFIGURING", "10";
     "uint8", "TRANSITION_STATE_CLEANINGUP", "11";
     "uint8", "TRANSITION_STATE_SHUTTINGDOWN", "12";
     "uint8", "TRANSITION_STATE_ACTIVATING", "13";
     "uint8", "TRANSITION_STATE_DEACTIVATING", "14";
     "uint8", "TRANSITION_STATE_ERRORPROCESSING", "15"]);

impl State {
    pub const PRIMARY_STATE_UNKNOWN: u8 = 0;
    pub const PRIMARY_STATE_UNCONFIGURED: u8 = 1;
    pub const PRIMARY_STATE_INACTIVE: u8 = 2;
    pub const PRIMARY_STATE_ACTIVE: u8 = 3;
    pub const PRIMARY_STATE_FINALIZED: u8 = 4;
    pub const TRANSITION_STATE_CONFIGURING: u8 = 10;
    pub const TRANSITION_STATE_CLEANINGUP: u8 = 11;
    pub const TRANSITION_STATE_SHUTTINGDOWN: u8 = 12;
    pub const TRANSITION_STATE_ACTIVATING: u8 = 13;
    pub const TRANSITION_STATE_DEACTIVATING: u8 = 14;
    pub const TRANSITION_STATE_ERRORPROCESSING: u8 = 15;
}

/// `lifecycle_msgs/msg/Transition`: a transition of the state machine.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Transition {
    pub id: u8,
    pub label: String,
}
ros_message!(Transition, "lifecycle_msgs/msg/Transition", TRANSITION_MSG, [id: "uint8", label: "string"],
    ["uint8", "TRANSITION_CREATE", "0";
     "uint8", "TRANSITION_CONFIGURE", "1";
     "uint8", "TRANSITION_CLEANUP", "2";
     "uint8", "TRANSITION_ACTIVATE", "3";
     "uint8", "TRANSITION_DEACTIVATE", "4";
     "uint8", "TRANSITION_UNCONFIGURED_SHUTDOWN", "5";
     "uint8", "TRANSITION_INACTIVE_SHUTDOWN", "6";
     "uint8", "TRANSITION_ACTIVE_SHUTDOWN", "7";
     "uint8", "TRANSITION_DESTROY", "8";
     "uint8", "TRANSITION_ON_CONFIGURE_SUCCESS", "10";
     "uint8", "TRANSITION_ON_CONFIGURE_FAILURE", "11";
     "uint8", "TRANSITION_ON_CONFIGURE_ERROR", "12";
     "uint8", "TRANSITION_ON_CLEANUP_SUCCESS", "20";
     "uint8", "TRANSITION_ON_CLEANUP_FAILURE", "21";
     "uint8", "TRANSITION_ON_CLEANUP_ERROR", "22";
     "uint8", "TRANSITION_ON_ACTIVATE_SUCCESS", "30";
     "uint8", "TRANSITION_ON_ACTIVATE_FAILURE", "31";
     "uint8", "TRANSITION_ON_ACTIVATE_ERROR", "32";
     "uint8", "TRANSITION_ON_DEACTIVATE_SUCCESS", "40";
     "uint8", "TRANSITION_ON_DEACTIVATE_FAILURE", "41";
     "uint8", "TRANSITION_ON_DEACTIVATE_ERROR", "42";
     "uint8", "TRANSITION_ON_SHUTDOWN_SUCCESS", "50";
     "uint8", "TRANSITION_ON_SHUTDOWN_FAILURE", "51";
     "uint8", "TRANSITION_ON_SHUTDOWN_ERROR", "52";
     "uint8", "TRANSITION_ON_ERROR_SUCCESS", "60";
     "uint8", "TRANSITION_ON_ERROR_FAILURE", "61";
     "uint8", "TRANSITION_ON_ERROR_ERROR", "62";
     "uint8", "TRANSITION_CALLBACK_SUCCESS", "97";
     "uint8", "TRANSITION_CALLBACK_FAILURE", "98";
     "uint8", "TRANSITION_CALLBACK_ERROR", "99"]);

impl Transition {
    pub const TRANSITION_CREATE: u8 = 0;
    pub const TRANSITION_CONFIGURE: u8 = 1;
    pub const TRANSITION_CLEANUP: u8 = 2;
    pub const TRANSITION_ACTIVATE: u8 = 3;
    pub const TRANSITION_DEACTIVATE: u8 = 4;
    pub const TRANSITION_UNCONFIGURED_SHUTDOWN: u8 = 5;
    pub const TRANSITION_INACTIVE_SHUTDOWN: u8 = 6;
    pub const TRANSITION_ACTIVE_SHUTDOWN: u8 = 7;
    pub const TRANSITION_DESTROY: u8 = 8;
    pub const TRANSITION_ON_CONFIGURE_SUCCESS: u8 = 10;
    pub const TRANSITION_ON_CONFIGURE_FAILURE: u8 = 11;
    pub const TRANSITION_ON_CONFIGURE_ERROR: u8 = 12;
    pub const TRANSITION_ON_CLEANUP_SUCCESS: u8 = 20;
    pub const TRANSITION_ON_CLEANUP_FAILURE: u8 = 21;
    pub const TRANSITION_ON_CLEANUP_ERROR: u8 = 22;
    pub const TRANSITION_ON_ACTIVATE_SUCCESS: u8 = 30;
    pub const TRANSITION_ON_ACTIVATE_FAILURE: u8 = 31;
    pub const TRANSITION_ON_ACTIVATE_ERROR: u8 = 32;
    pub const TRANSITION_ON_DEACTIVATE_SUCCESS: u8 = 40;
    pub const TRANSITION_ON_DEACTIVATE_FAILURE: u8 = 41;
    pub const TRANSITION_ON_DEACTIVATE_ERROR: u8 = 42;
    pub const TRANSITION_ON_SHUTDOWN_SUCCESS: u8 = 50;
    pub const TRANSITION_ON_SHUTDOWN_FAILURE: u8 = 51;
    pub const TRANSITION_ON_SHUTDOWN_ERROR: u8 = 52;
    pub const TRANSITION_ON_ERROR_SUCCESS: u8 = 60;
    pub const TRANSITION_ON_ERROR_FAILURE: u8 = 61;
    pub const TRANSITION_ON_ERROR_ERROR: u8 = 62;
    pub const TRANSITION_CALLBACK_SUCCESS: u8 = 97;
    pub const TRANSITION_CALLBACK_FAILURE: u8 = 98;
    pub const TRANSITION_CALLBACK_ERROR: u8 = 99;
}

/// `lifecycle_msgs/msg/TransitionDescription`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TransitionDescription {
    pub transition: Transition,
    pub start_state: State,
    pub goal_state: State,
}
ros_message!(TransitionDescription, "lifecycle_msgs/msg/TransitionDescription", TRANSITION_DESCRIPTION_MSG,
    [transition: "Transition", start_state: "State", goal_state: "State"], []);

/// `lifecycle_msgs/msg/TransitionEvent`: published on `~/transition_event`
/// at the end of every transition.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TransitionEvent {
    /// ns, on the node's clock.
    pub timestamp: u64,
    pub transition: Transition,
    pub start_state: State,
    pub goal_state: State,
}
ros_message!(TransitionEvent, "lifecycle_msgs/msg/TransitionEvent", TRANSITION_EVENT_MSG,
    [timestamp: "uint64", transition: "Transition", start_state: "State", goal_state: "State"], []);

/// Request of `lifecycle_msgs/srv/ChangeState`. Not in [`ALL_MESSAGES`]
/// (service parts of standard packages are never recorded).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChangeStateRequest {
    pub transition: Transition,
}
ros_message!(ChangeStateRequest, "lifecycle_msgs/srv/ChangeState_Request", srv_part(CHANGE_STATE_SRV, false),
    [transition: "Transition"], []);

/// Response of `lifecycle_msgs/srv/ChangeState`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChangeStateResponse {
    pub success: bool,
}
ros_message!(ChangeStateResponse, "lifecycle_msgs/srv/ChangeState_Response", srv_part(CHANGE_STATE_SRV, true),
    [success: "bool"], []);

/// `lifecycle_msgs/srv/ChangeState`.
#[derive(Clone, Copy, Debug, Default)]
pub struct ChangeState;

impl RosService for ChangeState {
    type Request = ChangeStateRequest;
    type Response = ChangeStateResponse;
    const TYPE_NAME: &'static str = "lifecycle_msgs/srv/ChangeState";
}

/// The request of the lifecycle services whose `.srv` request is empty: the
/// one byte rosidl gives every empty structure on the wire.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EmptyRequest {
    pub structure_needs_at_least_one_member: u8,
}
ros_message!(EmptyRequest, "lifecycle_msgs/srv/GetState_Request", srv_part(GET_STATE_SRV, false),
    [structure_needs_at_least_one_member: "uint8"], []);

/// Response of `lifecycle_msgs/srv/GetState`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetStateResponse {
    pub current_state: State,
}
ros_message!(GetStateResponse, "lifecycle_msgs/srv/GetState_Response", srv_part(GET_STATE_SRV, true),
    [current_state: "State"], []);

/// `lifecycle_msgs/srv/GetState`.
#[derive(Clone, Copy, Debug, Default)]
pub struct GetState;

impl RosService for GetState {
    type Request = EmptyRequest;
    type Response = GetStateResponse;
    const TYPE_NAME: &'static str = "lifecycle_msgs/srv/GetState";
}

/// Response of `lifecycle_msgs/srv/GetAvailableStates`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetAvailableStatesResponse {
    pub available_states: Vec<State>,
}
ros_message!(GetAvailableStatesResponse, "lifecycle_msgs/srv/GetAvailableStates_Response",
    srv_part(GET_AVAILABLE_STATES_SRV, true), [available_states: "State[]"], []);

/// `lifecycle_msgs/srv/GetAvailableStates`.
#[derive(Clone, Copy, Debug, Default)]
pub struct GetAvailableStates;

impl RosService for GetAvailableStates {
    type Request = EmptyRequest;
    type Response = GetAvailableStatesResponse;
    const TYPE_NAME: &'static str = "lifecycle_msgs/srv/GetAvailableStates";
}

/// Response of `lifecycle_msgs/srv/GetAvailableTransitions` (also the type
/// of `~/get_transition_graph`).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetAvailableTransitionsResponse {
    pub available_transitions: Vec<TransitionDescription>,
}
ros_message!(GetAvailableTransitionsResponse, "lifecycle_msgs/srv/GetAvailableTransitions_Response",
    srv_part(GET_AVAILABLE_TRANSITIONS_SRV, true), [available_transitions: "TransitionDescription[]"], []);

/// `lifecycle_msgs/srv/GetAvailableTransitions`.
#[derive(Clone, Copy, Debug, Default)]
pub struct GetAvailableTransitions;

impl RosService for GetAvailableTransitions {
    type Request = EmptyRequest;
    type Response = GetAvailableTransitionsResponse;
    const TYPE_NAME: &'static str = "lifecycle_msgs/srv/GetAvailableTransitions";
}
