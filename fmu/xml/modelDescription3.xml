<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="ArticulatedTractorTrailer" instantiationToken="{8c4e810f-3df3-4a00-8276-176fa3c9f003}"
  description="Kinematic articulated tractor with front steering towing a trailer (Murillo et al. 2022)" version="@FMU_VERSION@" generationTool="tractor-sil (hand-written C)" generationDateAndTime="@GENERATION_DATE_AND_TIME@">
  <CoSimulation modelIdentifier="ArticulatedTractorTrailer" canHandleVariableCommunicationStepSize="true"
    hasEventMode="false" canReturnEarlyAfterIntermediateUpdate="false" providesIntermediateUpdate="false"
    canGetAndSetFMUState="true" canSerializeFMUState="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/><DisplayUnit name="deg/s" factor="57.29577951308232"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: call sequence, invalid parameters, non-finite values, stop time, jackknife"/>
    <Category name="logStatusDiscard" description="discarded calls: FMI 3 values outside min/max, status requests"/>
    <Category name="logCalls" description="every FMI call (off unless loggingOn or SetDebugLogging enables it)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="20" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" description="simulation time" unit="s"/>
    <Float64 name="x_t" valueReference="1" description="trailer axle centre, x (world)" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="y_t" valueReference="2" description="trailer axle centre, y (world)" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="theta_r" valueReference="3" description="rear-block (tractor rear) yaw, counter-clockwise from +x" causality="output" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="gamma" valueReference="4" description="articulation angle = front yaw - rear yaw, positive left" causality="output" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="beta" valueReference="5" description="hitch angle theta_r - theta_t" causality="output" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="phi" valueReference="6" description="front wheel steering angle relative to the front block, positive left" causality="output" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="gamma_cmd" valueReference="7" description="servo command for gamma (integral of omega1); equals gamma without lag" causality="local" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="phi_cmd" valueReference="8" description="servo command for phi (integral of omega2); equals phi without lag" causality="local" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="v_act" valueReference="9" description="actual front axle speed (= v_f without speed lag)" causality="output" variability="continuous" initial="calculated" unit="m/s"/>
    <Float64 name="theta_t" valueReference="19" description="trailer yaw theta_r - beta" causality="output" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="x_r" valueReference="20" description="tractor rear axle centre, x" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="y_r" valueReference="21" description="tractor rear axle centre, y" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="x_f" valueReference="22" description="tractor front axle centre, x" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="y_f" valueReference="23" description="tractor front axle centre, y" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="theta_f" valueReference="24" description="front-block yaw theta_r + gamma" causality="output" variability="continuous" initial="calculated" unit="rad"/>
    <Float64 name="x_h" valueReference="25" description="hitch point, x" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="y_h" valueReference="26" description="hitch point, y" causality="output" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="v_f" valueReference="27" description="front axle speed command (forward positive)" causality="input" variability="continuous" unit="m/s" min="-30" max="30" start="0"/>
    <Float64 name="omega1" valueReference="28" description="articulation rate command (d gamma/dt)" causality="input" variability="continuous" unit="rad/s" min="-10" max="10" start="0"/>
    <Float64 name="omega2" valueReference="29" description="steering rate command (d phi/dt)" causality="input" variability="continuous" unit="rad/s" min="-10" max="10" start="0"/>
    <Float64 name="L_f" valueReference="30" description="articulation joint to front axle" causality="parameter" variability="fixed" initial="exact" unit="m" min="0" start="0.8"/>
    <Float64 name="L_r" valueReference="31" description="rear axle to articulation joint" causality="parameter" variability="fixed" initial="exact" unit="m" min="0" start="1.3"/>
    <Float64 name="d1" valueReference="32" description="rear axle to hitch point (behind the rear axle)" causality="parameter" variability="fixed" initial="exact" unit="m" min="0" start="0.5"/>
    <Float64 name="d2" valueReference="33" description="hitch point to trailer axle, must be > 0" causality="parameter" variability="fixed" initial="exact" unit="m" min="0.01" start="1.3"/>
    <Float64 name="gamma_max" valueReference="34" description="articulation limit: gamma saturates at +-gamma_max" causality="parameter" variability="fixed" initial="exact" unit="rad" min="0.001" max="3.1" start="1.0471975511965976"/>
    <Float64 name="phi_max" valueReference="35" description="steering limit: phi saturates at +-phi_max" causality="parameter" variability="fixed" initial="exact" unit="rad" min="0.001" max="1.5" start="1.0471975511965976"/>
    <Float64 name="x_t0" valueReference="36" description="initial trailer axle x" causality="parameter" variability="fixed" initial="exact" unit="m" start="0.0"/>
    <Float64 name="y_t0" valueReference="37" description="initial trailer axle y" causality="parameter" variability="fixed" initial="exact" unit="m" start="0.0"/>
    <Float64 name="theta_r0" valueReference="38" description="initial rear-block yaw" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0.0"/>
    <Float64 name="gamma0" valueReference="39" description="initial articulation angle" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0.0"/>
    <Float64 name="beta0" valueReference="40" description="initial hitch angle" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0.0"/>
    <Float64 name="phi0" valueReference="41" description="initial steering angle" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0.0"/>
    <Float64 name="v_f0" valueReference="42" description="initial actual speed (only used with tau_v > 0)" causality="parameter" variability="fixed" initial="exact" unit="m/s" min="-30" max="30" start="0.0"/>
    <Float64 name="tau_gamma" valueReference="43" description="articulation servo time constant, 0 = no lag" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" start="0.0"/>
    <Float64 name="tau_phi" valueReference="44" description="steering servo time constant, 0 = no lag" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" start="0.0"/>
    <Float64 name="tau_v" valueReference="45" description="speed time constant, 0 = no lag" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" start="0.0"/>
    <Float64 name="h_max" valueReference="46" description="largest internal RK4 sub-step (smaller if a lag time constant, the speed or a short trailer needs it)" causality="parameter" variability="fixed" initial="exact" unit="s" min="1e-06" max="0.1" start="0.02"/>
    <Float64 name="beta_max" valueReference="47" description="jackknife limit: a step that would take |beta| beyond it is refused" causality="parameter" variability="fixed" initial="exact" unit="rad" min="0.001" start="1.5707963267948966"/>
    <Float64 name="drift_x" valueReference="48" description="side slope: world-frame x velocity the whole vehicle slides at while it moves (0 = none)" causality="parameter" variability="fixed" initial="exact" unit="m/s" min="-1" max="1" start="0.0"/>
    <Float64 name="drift_y" valueReference="49" description="side slope: world-frame y velocity the whole vehicle slides at while it moves (0 = none)" causality="parameter" variability="fixed" initial="exact" unit="m/s" min="-1" max="1" start="0.0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies=""/>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="6" dependencies=""/>
    <Output valueReference="9" dependencies="27"/>
    <Output valueReference="19" dependencies=""/>
    <Output valueReference="20" dependencies=""/>
    <Output valueReference="21" dependencies=""/>
    <Output valueReference="22" dependencies=""/>
    <Output valueReference="23" dependencies=""/>
    <Output valueReference="24" dependencies=""/>
    <Output valueReference="25" dependencies=""/>
    <Output valueReference="26" dependencies=""/>
    <InitialUnknown valueReference="1"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="19"/>
    <InitialUnknown valueReference="20"/>
    <InitialUnknown valueReference="21"/>
    <InitialUnknown valueReference="22"/>
    <InitialUnknown valueReference="23"/>
    <InitialUnknown valueReference="24"/>
    <InitialUnknown valueReference="25"/>
    <InitialUnknown valueReference="26"/>
  </ModelStructure>
</fmiModelDescription>
