<?xml version="1.0" encoding="UTF-8"?>
<!-- A two-mass motor with a compliant, backlashed shaft: a foreign FMU for
     hilsim's import tests (twomass.c), written by hand against FMI 3.0. -->
<fmiModelDescription fmiVersion="3.0" modelName="twomass" instantiationToken="{twomass-backlash-1}"
  description="DC motor, compliant shaft with backlash, load inertia" generationTool="hand"
  variableNamingConvention="structured">
  <CoSimulation modelIdentifier="twomass" canHandleVariableCommunicationStepSize="true"
    fixedInternalStepSize="1e-05" hasEventMode="false"/>
  <UnitDefinitions>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="duty" valueReference="1" causality="input" variability="continuous" start="0"/>
    <Float64 name="load_torque" valueReference="2" causality="input" variability="continuous" start="0" unit="N.m"/>
    <Float64 name="Vbat" valueReference="3" causality="parameter" variability="fixed" start="48"/>
    <Float64 name="R" valueReference="4" causality="parameter" variability="fixed" start="2.45"/>
    <Float64 name="L" valueReference="5" causality="parameter" variability="fixed" start="0.000513"/>
    <Float64 name="Kt" valueReference="6" causality="parameter" variability="fixed" start="0.0538"/>
    <Float64 name="Ke" valueReference="7" causality="parameter" variability="fixed" start="0.0538"/>
    <Float64 name="J1" valueReference="8" causality="parameter" variability="fixed" start="3.47e-06"/>
    <Float64 name="J2" valueReference="9" causality="parameter" variability="fixed" start="6e-06"/>
    <Float64 name="k" valueReference="10" causality="parameter" variability="fixed" start="2"/>
    <Float64 name="c" valueReference="11" causality="parameter" variability="fixed" start="0.0002"/>
    <Float64 name="gap" valueReference="12" causality="parameter" variability="fixed" start="0.01" unit="rad"/>
    <Float64 name="b1" valueReference="13" causality="parameter" variability="fixed" start="1e-06"/>
    <Float64 name="b2" valueReference="14" causality="parameter" variability="fixed" start="1e-06"/>
    <Int32 name="fail_after_steps" valueReference="15" causality="parameter" variability="fixed" start="0"/>
    <Float64 name="motor.angle" valueReference="16" causality="output" variability="continuous" unit="rad"/>
    <Float64 name="motor.speed" valueReference="17" causality="output" variability="continuous" unit="rad/s"/>
    <Float64 name="load.angle" valueReference="18" causality="output" variability="continuous" unit="rad"/>
    <Float64 name="load.speed" valueReference="19" causality="output" variability="continuous" unit="rad/s"/>
    <Float64 name="current" valueReference="20" causality="output" variability="continuous" unit="A"/>
    <Float64 name="shaft_torque" valueReference="21" causality="output" variability="continuous" unit="N.m"/>
    <Float64 name="spin_us" valueReference="22" causality="parameter" variability="fixed" start="0"/>
    <Float64 name="terminate_after_steps" valueReference="23" causality="parameter" variability="fixed" start="0"/>
    <Float64 name="crash_at_step" valueReference="24" causality="parameter" variability="fixed" start="0"/>
    <Float64 name="hang_at_step" valueReference="25" causality="parameter" variability="fixed" start="0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="16" dependencies=""/>
    <Output valueReference="17" dependencies=""/>
    <Output valueReference="18" dependencies=""/>
    <Output valueReference="19" dependencies=""/>
    <Output valueReference="20" dependencies=""/>
    <Output valueReference="21" dependencies=""/>
    <InitialUnknown valueReference="16"/>
    <InitialUnknown valueReference="17"/>
    <InitialUnknown valueReference="18"/>
    <InitialUnknown valueReference="19"/>
    <InitialUnknown valueReference="20"/>
    <InitialUnknown valueReference="21"/>
  </ModelStructure>
</fmiModelDescription>
