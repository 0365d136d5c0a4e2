<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ArticulatedTractorTrailer" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  description="Kinematic articulated tractor with front steering towing a trailer (Murillo et al. 2022)" version="@FMU_VERSION@" generationTool="tractor-sil (hand-written C)" generationDateAndTime="@GENERATION_DATE_AND_TIME@" numberOfEventIndicators="5">
  <ModelExchange modelIdentifier="ArticulatedTractorTrailer" canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true">
      <SourceFiles>
        <File name="model.c"/>
        <File name="instance.c"/>
        <File name="snapshot.c"/>
        <File name="real_text.c"/>
        <File name="fmi2.c"/>
      </SourceFiles>
  </ModelExchange>
  <CoSimulation modelIdentifier="ArticulatedTractorTrailer" canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true">
      <SourceFiles>
        <File name="model.c"/>
        <File name="instance.c"/>
        <File name="snapshot.c"/>
        <File name="real_text.c"/>
        <File name="fmi2.c"/>
      </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/><DisplayUnit name="deg/s" factor="57.29577951308232"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors: call sequence, invalid parameters, non-finite values, stop time, jackknife"/>
    <Category name="logStatusDiscard" description="discarded calls: FMI 3 values outside min/max, status requests"/>
    <Category name="logCalls" description="every FMI call (off unless loggingOn or SetDebugLogging enables it)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="20" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="x_t" valueReference="1" description="trailer axle centre, x (world)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y_t" valueReference="2" description="trailer axle centre, y (world)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="theta_r" valueReference="3" description="rear-block (tractor rear) yaw, counter-clockwise from +x" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="gamma" valueReference="4" description="articulation angle = front yaw - rear yaw, positive left" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="beta" valueReference="5" description="hitch angle theta_r - theta_t" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="phi" valueReference="6" description="front wheel steering angle relative to the front block, positive left" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="gamma_cmd" valueReference="7" description="servo command for gamma (integral of omega1); equals gamma without lag" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="phi_cmd" valueReference="8" description="servo command for phi (integral of omega2); equals phi without lag" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="v_act" valueReference="9" description="actual front axle speed (= v_f without speed lag)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="der(x_t)" valueReference="10" description="time derivative of x_t" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="1"/>
    </ScalarVariable>
    <ScalarVariable name="der(y_t)" valueReference="11" description="time derivative of y_t" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="2"/>
    </ScalarVariable>
    <ScalarVariable name="der(theta_r)" valueReference="12" description="time derivative of theta_r" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="3"/>
    </ScalarVariable>
    <ScalarVariable name="der(gamma)" valueReference="13" description="time derivative of gamma" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="4"/>
    </ScalarVariable>
    <ScalarVariable name="der(beta)" valueReference="14" description="time derivative of beta" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="5"/>
    </ScalarVariable>
    <ScalarVariable name="der(phi)" valueReference="15" description="time derivative of phi" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="6"/>
    </ScalarVariable>
    <ScalarVariable name="der(gamma_cmd)" valueReference="16" description="time derivative of gamma_cmd" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="7"/>
    </ScalarVariable>
    <ScalarVariable name="der(phi_cmd)" valueReference="17" description="time derivative of phi_cmd" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="8"/>
    </ScalarVariable>
    <ScalarVariable name="der(v_act)" valueReference="18" description="time derivative of v_act" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="9"/>
    </ScalarVariable>
    <ScalarVariable name="theta_t" valueReference="19" description="trailer yaw theta_r - beta" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="x_r" valueReference="20" description="tractor rear axle centre, x" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y_r" valueReference="21" description="tractor rear axle centre, y" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="x_f" valueReference="22" description="tractor front axle centre, x" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y_f" valueReference="23" description="tractor front axle centre, y" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="theta_f" valueReference="24" description="front-block yaw theta_r + gamma" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="x_h" valueReference="25" description="hitch point, x" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y_h" valueReference="26" description="hitch point, y" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="v_f" valueReference="27" description="front axle speed command (forward positive)" causality="input" variability="continuous">
      <Real unit="m/s" min="-30" max="30" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega1" valueReference="28" description="articulation rate command (d gamma/dt)" causality="input" variability="continuous">
      <Real unit="rad/s" min="-10" max="10" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega2" valueReference="29" description="steering rate command (d phi/dt)" causality="input" variability="continuous">
      <Real unit="rad/s" min="-10" max="10" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="L_f" valueReference="30" description="articulation joint to front axle" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.8"/>
    </ScalarVariable>
    <ScalarVariable name="L_r" valueReference="31" description="rear axle to articulation joint" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="1.3"/>
    </ScalarVariable>
    <ScalarVariable name="d1" valueReference="32" description="rear axle to hitch point (behind the rear axle)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="d2" valueReference="33" description="hitch point to trailer axle, must be > 0" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.01" start="1.3"/>
    </ScalarVariable>
    <ScalarVariable name="gamma_max" valueReference="34" description="articulation limit: gamma saturates at +-gamma_max" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" min="0.001" max="3.1" start="1.0471975511965976"/>
    </ScalarVariable>
    <ScalarVariable name="phi_max" valueReference="35" description="steering limit: phi saturates at +-phi_max" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" min="0.001" max="1.5" start="1.0471975511965976"/>
    </ScalarVariable>
    <ScalarVariable name="x_t0" valueReference="36" description="initial trailer axle x" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="y_t0" valueReference="37" description="initial trailer axle y" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="theta_r0" valueReference="38" description="initial rear-block yaw" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="gamma0" valueReference="39" description="initial articulation angle" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="beta0" valueReference="40" description="initial hitch angle" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="phi0" valueReference="41" description="initial steering angle" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="v_f0" valueReference="42" description="initial actual speed (only used with tau_v > 0)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" min="-30" max="30" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="tau_gamma" valueReference="43" description="articulation servo time constant, 0 = no lag" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="tau_phi" valueReference="44" description="steering servo time constant, 0 = no lag" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="tau_v" valueReference="45" description="speed time constant, 0 = no lag" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="h_max" valueReference="46" description="largest internal RK4 sub-step (smaller if a lag time constant, the speed or a short trailer needs it)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="1e-06" max="0.1" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="beta_max" valueReference="47" description="jackknife limit: a step that would take |beta| beyond it is refused" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" min="0.001" start="1.5707963267948966"/>
    </ScalarVariable>
    <ScalarVariable name="drift_x" valueReference="48" description="side slope: world-frame x velocity the whole vehicle slides at while it moves (0 = none)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" min="-1" max="1" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="drift_y" valueReference="49" description="side slope: world-frame y velocity the whole vehicle slides at while it moves (0 = none)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" min="-1" max="1" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies="1"/>
      <Unknown index="2" dependencies="2"/>
      <Unknown index="3" dependencies="3"/>
      <Unknown index="4" dependencies="4"/>
      <Unknown index="5" dependencies="5"/>
      <Unknown index="6" dependencies="6"/>
      <Unknown index="9" dependencies="9 27"/>
      <Unknown index="19" dependencies="3 5"/>
      <Unknown index="20" dependencies="1 3 5"/>
      <Unknown index="21" dependencies="1 3 5"/>
      <Unknown index="22" dependencies="1 3 4 5"/>
      <Unknown index="23" dependencies="1 3 4 5"/>
      <Unknown index="24" dependencies="3 4"/>
      <Unknown index="25" dependencies="1 3 5"/>
      <Unknown index="26" dependencies="1 3 5"/>
    </Outputs>
    <Derivatives>
      <Unknown index="10" dependencies="3 4 5 6 7 9 27 28"/>
      <Unknown index="11" dependencies="3 4 5 6 7 9 27 28"/>
      <Unknown index="12" dependencies="4 6 7 9 27 28"/>
      <Unknown index="13" dependencies="4 7 28"/>
      <Unknown index="14" dependencies="4 5 6 7 9 27 28"/>
      <Unknown index="15" dependencies="6 8 29"/>
      <Unknown index="16" dependencies="7 28"/>
      <Unknown index="17" dependencies="8 29"/>
      <Unknown index="18" dependencies="9 27"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
