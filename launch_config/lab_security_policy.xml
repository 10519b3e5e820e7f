<?xml version="1.0" encoding="UTF-8"?>
<!--
  A lab's DDS-Security policy (sros2's policy format), the policy file of
  `bfp security create-enclave KEYSTORE /NAME` (docs/security.md; an XML
  comment may not hold a double hyphen, so the option is not spelled out
  here). One enclave per process:
    /bfp_force_node  the node (its default enclave: its fully qualified name)
    /lab/driver      the instrument's drivers: may publish the node's inputs
    /lab/viewer      a viewer (rqt, Foxglove bridge, a logger): may only read estimates
    /lab/operator    an operator's console: may set the node's parameters
  Every process may also publish rosout and parameter_events (every ROS 2
  node does); ros_discovery_info is granted to every enclave by bfp security
  as by sros2. Anything not listed is denied.
-->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/bfp_force_node">
      <profiles>
        <profile ns="/" node="bfp_force_node">
          <topics subscribe="ALLOW">
            <topic>piezo/position</topic>
            <topic>pipette/pressure</topic>
            <topic>/clock</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>force/estimate</topic>
            <topic>force/wrench</topic>
            <topic>stiffness</topic>
            <topic>contact_events</topic>
            <topic>/diagnostics</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>~/transition_event</topic>
          </topics>
          <services reply="ALLOW">
            <service>recompute_stiffness</service>
            <service>tare</service>
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/change_state</service>
            <service>~/get_state</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_transition_graph</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/lab/driver">
      <profiles>
        <profile ns="/" node="driver">
          <topics publish="ALLOW">
            <topic>piezo/position</topic>
            <topic>pipette/pressure</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/lab/viewer">
      <profiles>
        <profile ns="/" node="viewer">
          <topics subscribe="ALLOW">
            <topic>force/estimate</topic>
            <topic>force/wrench</topic>
            <topic>stiffness</topic>
            <topic>contact_events</topic>
            <topic>/diagnostics</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics publish="DENY">
            <topic>piezo/position</topic>
            <topic>pipette/pressure</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/lab/operator">
      <profiles>
        <profile ns="/" node="operator">
          <services request="ALLOW">
            <service>/bfp_force_node/list_parameters</service>
            <service>/bfp_force_node/describe_parameters</service>
            <service>/bfp_force_node/get_parameters</service>
            <service>/bfp_force_node/set_parameters</service>
            <service>/bfp_force_node/set_parameters_atomically</service>
            <service>recompute_stiffness</service>
            <service>tare</service>
          </services>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
            <topic>force/estimate</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
