<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="RotatingPlate" guid="{f21cf3bf-07df-cdba-eef9-41535158438b}" description="Thin plate spun by a hub (docs/model.md): ssss plate, in-plane fixed, level stiffened, 3x3 transverse modes" version="0.1.0" generationTool="rotating-plate 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="RotatingPlate" needsExecutionTool="false" completedIntegratorStepNotNeeded="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>
  <CoSimulation modelIdentifier="RotatingPlate" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>
  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.549296585513721" offset="0"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit s="-2" rad="1"/>
    </Unit>
    <Unit name="Pa">
      <BaseUnit kg="1" m="-1" s="-2"/>
    </Unit>
    <Unit name="kg/m3">
      <BaseUnit kg="1" m="-3"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="kg.m2/s">
      <BaseUnit kg="1" m="2" s="-1"/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="Messages with status fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages with status fmi2Discard"/>
    <Category name="logStatusError" description="Messages with status fmi2Error"/>
    <Category name="logStatusFatal" description="Messages with status fmi2Fatal"/>
    <Category name="logAll" description="All messages, including the trace of every FMI call (status fmi2OK)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="30" tolerance="1e-8" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="omega" valueReference="1" description="hub angular velocity" causality="input" variability="continuous">
      <Real unit="rad/s" displayUnit="rpm" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="omega_dot" valueReference="2" description="hub angular acceleration; between communication points omega = omega_k + omega_dot_k (t - t_k), omega_dot held" causality="input" variability="continuous">
      <Real unit="rad/s2" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="plate.a" valueReference="10" description="radial side a" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="plate.b" valueReference="11" description="transverse side b" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="plate.h" valueReference="12" description="thickness h" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="material.E" valueReference="13" description="Young's modulus" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" start="210000000000"/>
    </ScalarVariable>
    <ScalarVariable name="material.nu" valueReference="14" description="Poisson's ratio, in (-1, 0.5)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="material.rho" valueReference="15" description="density" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/m3" start="7850"/>
    </ScalarVariable>
    <ScalarVariable name="hub.R" valueReference="16" description="hub radius (root offset from the axis)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="hub.theta" valueReference="17" description="axis angle: axis n = (0, cos theta, sin theta) in the plate frame" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="damping.alpha" valueReference="18" description="Rayleigh mass coefficient" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="damping.beta" valueReference="19" description="Rayleigh stiffness coefficient" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="solver.rtol" valueReference="20" description="relative tolerance of the internal integrator; a value set here takes precedence over the tolerance of fmi2SetupExperiment" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" start="1e-8"/>
    </ScalarVariable>
    <ScalarVariable name="solver.atol" valueReference="21" description="absolute tolerance of the internal integrator (on q in m and qd in m/s); start: the configuration's, 5e-11 times its plate.h where it names none" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" start="1e-12"/>
    </ScalarVariable>
    <ScalarVariable name="q_start[1]" valueReference="300000" description="initial value of q[1]: transverse w3 basis function (1,1) (x index first); order: transverse modes, x index fastest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd_start[1]" valueReference="400000" description="initial value of qd[1]" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_start[2]" valueReference="300001" description="initial value of q[2]: transverse w3 basis function (2,1) (x index first); order: transverse modes, x index fastest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd_start[2]" valueReference="400001" description="initial value of qd[2]" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_start[3]" valueReference="300002" description="initial value of q[3]: transverse w3 basis function (3,1) (x index first); order: transverse modes, x index fastest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd_start[3]" valueReference="400002" description="initial value of qd[3]" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_start[4]" valueReference="300003" description="initial value of q[4]: transverse w3 basis function (1,2) (x index first); order: transverse modes, x index fastest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd_start[4]" valueReference="400003" description="initial value of qd[4]" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_start[5]" valueReference="300004" description="initial value of q[5]: transverse w3 basis function (2,2) (x index first); order: transverse modes, x index fastest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd_start[5]" valueReference="400004" description="initial value of qd[5]" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_start[6]" valueReference="300005" description="initial value of q[6]: transverse w3 basis function (3,2) (x index first); order: transverse modes, x index fastest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd_start[6]" valueReference="400005" description="initial value of qd[6]" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_start[7]" valueReference="300006" description="initial value of q[7]: transverse w3 basis function (1,3) (x index first); order: transverse modes, x index fastest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd_start[7]" valueReference="400006" description="initial value of qd[7]" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_start[8]" valueReference="300007" description="initial value of q[8]: transverse w3 basis function (2,3) (x index first); order: transverse modes, x index fastest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd_start[8]" valueReference="400007" description="initial value of qd[8]" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q_start[9]" valueReference="300008" description="initial value of q[9]: transverse w3 basis function (3,3) (x index first); order: transverse modes, x index fastest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd_start[9]" valueReference="400008" description="initial value of qd[9]" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q[1]" valueReference="100000" description="modal coordinate: transverse w3 basis function (1,1) (x index first); order: transverse modes, x index fastest" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" nominal="1.6983756535974683e-7"/>
    </ScalarVariable>
    <ScalarVariable name="q[2]" valueReference="100001" description="modal coordinate: transverse w3 basis function (2,1) (x index first); order: transverse modes, x index fastest" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" nominal="3.317139948432556e-8"/>
    </ScalarVariable>
    <ScalarVariable name="q[3]" valueReference="100002" description="modal coordinate: transverse w3 basis function (3,1) (x index first); order: transverse modes, x index fastest" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" nominal="2e-8"/>
    </ScalarVariable>
    <ScalarVariable name="q[4]" valueReference="100003" description="modal coordinate: transverse w3 basis function (1,2) (x index first); order: transverse modes, x index fastest" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" nominal="2e-8"/>
    </ScalarVariable>
    <ScalarVariable name="q[5]" valueReference="100004" description="modal coordinate: transverse w3 basis function (2,2) (x index first); order: transverse modes, x index fastest" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" nominal="2e-8"/>
    </ScalarVariable>
    <ScalarVariable name="q[6]" valueReference="100005" description="modal coordinate: transverse w3 basis function (3,2) (x index first); order: transverse modes, x index fastest" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" nominal="2e-8"/>
    </ScalarVariable>
    <ScalarVariable name="q[7]" valueReference="100006" description="modal coordinate: transverse w3 basis function (1,3) (x index first); order: transverse modes, x index fastest" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" nominal="2e-8"/>
    </ScalarVariable>
    <ScalarVariable name="q[8]" valueReference="100007" description="modal coordinate: transverse w3 basis function (2,3) (x index first); order: transverse modes, x index fastest" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" nominal="2e-8"/>
    </ScalarVariable>
    <ScalarVariable name="q[9]" valueReference="100008" description="modal coordinate: transverse w3 basis function (3,3) (x index first); order: transverse modes, x index fastest" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" nominal="2e-8"/>
    </ScalarVariable>
    <ScalarVariable name="qd[1]" valueReference="200000" description="rate of q[1]" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.0002623596245551701" derivative="33"/>
    </ScalarVariable>
    <ScalarVariable name="qd[2]" valueReference="200001" description="rate of q[2]" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="8.198738267349065e-5" derivative="34"/>
    </ScalarVariable>
    <ScalarVariable name="qd[3]" valueReference="200002" description="rate of q[3]" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="8.032793244516385e-5" derivative="35"/>
    </ScalarVariable>
    <ScalarVariable name="qd[4]" valueReference="200003" description="rate of q[4]" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.00010504421935136812" derivative="36"/>
    </ScalarVariable>
    <ScalarVariable name="qd[5]" valueReference="200004" description="rate of q[5]" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.00012358143453102124" derivative="37"/>
    </ScalarVariable>
    <ScalarVariable name="qd[6]" valueReference="200005" description="rate of q[6]" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.00015447679316377662" derivative="38"/>
    </ScalarVariable>
    <ScalarVariable name="qd[7]" valueReference="200006" description="rate of q[7]" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.00022862565388238952" derivative="39"/>
    </ScalarVariable>
    <ScalarVariable name="qd[8]" valueReference="200007" description="rate of q[8]" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.00024716286906204264" derivative="40"/>
    </ScalarVariable>
    <ScalarVariable name="qd[9]" valueReference="200008" description="rate of q[9]" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.00027805822769479783" derivative="41"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd[1])" valueReference="500000" description="modal acceleration, d qd[1] / dt at the current state and inputs (omega, omega_dot)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="42"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd[2])" valueReference="500001" description="modal acceleration, d qd[2] / dt at the current state and inputs (omega, omega_dot)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="43"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd[3])" valueReference="500002" description="modal acceleration, d qd[3] / dt at the current state and inputs (omega, omega_dot)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="44"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd[4])" valueReference="500003" description="modal acceleration, d qd[4] / dt at the current state and inputs (omega, omega_dot)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="45"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd[5])" valueReference="500004" description="modal acceleration, d qd[5] / dt at the current state and inputs (omega, omega_dot)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="46"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd[6])" valueReference="500005" description="modal acceleration, d qd[6] / dt at the current state and inputs (omega, omega_dot)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="47"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd[7])" valueReference="500006" description="modal acceleration, d qd[7] / dt at the current state and inputs (omega, omega_dot)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="48"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd[8])" valueReference="500007" description="modal acceleration, d qd[8] / dt at the current state and inputs (omega, omega_dot)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="49"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd[9])" valueReference="500008" description="modal acceleration, d qd[9] / dt at the current state and inputs (omega, omega_dot)" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="50"/>
    </ScalarVariable>
    <ScalarVariable name="w_probe" valueReference="30" description="transverse deflection w3 at the probe point" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="tau_hub" valueReference="31" description="torque the hub applies about its axis, tau = dH/dt (at condensed levels terms in the derivative of omega_dot are dropped)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="J_eff" valueReference="32" description="d tau_hub / d omega_dot at the current state" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <ScalarVariable name="tau_state" valueReference="33" description="tau_hub - J_eff * omega_dot (at condensed levels it keeps small terms in omega_dot^2, docs/model.md §5.5)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="energy.kinetic" valueReference="34" description="relative kinetic energy T2 of the modelled inertia" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="energy.strain" valueReference="35" description="strain energy U_b + U_m" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="energy.jacobi" valueReference="36" description="Jacobi integral T2 - T0 + U_b + U_m (constant -omega^2 J0/2 omitted); conserved at constant omega without damping" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="angular_momentum" valueReference="37" description="angular momentum of the plate about the axis H" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg.m2/s"/>
    </ScalarVariable>
    <ScalarVariable name="J_axis" valueReference="38" description="inertia of the deformed plate about the axis J(q)" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg.m2"/>
    </ScalarVariable>
    <ScalarVariable name="structure.n_states" valueReference="50" description="number of modal coordinates q" causality="local" variability="constant" initial="exact">
      <Integer start="9"/>
    </ScalarVariable>
    <ScalarVariable name="structure.transverse_x" valueReference="51" description="transverse modes along x" causality="local" variability="constant" initial="exact">
      <Integer start="3"/>
    </ScalarVariable>
    <ScalarVariable name="structure.transverse_y" valueReference="52" description="transverse modes along y" causality="local" variability="constant" initial="exact">
      <Integer start="3"/>
    </ScalarVariable>
    <ScalarVariable name="structure.inplane_x" valueReference="53" description="in-plane modes along x" causality="local" variability="constant" initial="exact">
      <Integer start="10"/>
    </ScalarVariable>
    <ScalarVariable name="structure.inplane_y" valueReference="54" description="in-plane modes along y" causality="local" variability="constant" initial="exact">
      <Integer start="10"/>
    </ScalarVariable>
    <ScalarVariable name="solver.max_steps" valueReference="55" description="most internal integrator steps in one fmi2DoStep; a step needing more is refused with fmi2Discard" causality="parameter" variability="tunable" initial="exact">
      <Integer start="100000"/>
    </ScalarVariable>
    <ScalarVariable name="structure.level" valueReference="60" description="model level" causality="local" variability="constant" initial="exact">
      <String start="stiffened"/>
    </ScalarVariable>
    <ScalarVariable name="structure.boundary" valueReference="61" description="transverse boundary case" causality="local" variability="constant" initial="exact">
      <String start="ssss"/>
    </ScalarVariable>
    <ScalarVariable name="structure.inplane" valueReference="62" description="in-plane boundary condition" causality="local" variability="constant" initial="exact">
      <String start="fixed"/>
    </ScalarVariable>
    <ScalarVariable name="structure.method" valueReference="63" description="integration method in use" causality="local" variability="constant" initial="exact">
      <String start="cexp+dop853"/>
    </ScalarVariable>
    <ScalarVariable name="structure.rotary_inertia" valueReference="70" description="rotary inertia of the thickness fibres included" causality="local" variability="constant" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="33" dependencies="33"/>
      <Unknown index="34" dependencies="34"/>
      <Unknown index="35" dependencies="35"/>
      <Unknown index="36" dependencies="36"/>
      <Unknown index="37" dependencies="37"/>
      <Unknown index="38" dependencies="38"/>
      <Unknown index="39" dependencies="39"/>
      <Unknown index="40" dependencies="40"/>
      <Unknown index="41" dependencies="41"/>
      <Unknown index="42" dependencies="42"/>
      <Unknown index="43" dependencies="43"/>
      <Unknown index="44" dependencies="44"/>
      <Unknown index="45" dependencies="45"/>
      <Unknown index="46" dependencies="46"/>
      <Unknown index="47" dependencies="47"/>
      <Unknown index="48" dependencies="48"/>
      <Unknown index="49" dependencies="49"/>
      <Unknown index="50" dependencies="50"/>
      <Unknown index="60" dependencies="33 34 35 36 37 38 39 40 41"/>
      <Unknown index="61" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="62" dependencies="1 33 34 35 36 37 38 39 40 41"/>
      <Unknown index="63" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="64" dependencies="42 43 44 45 46 47 48 49 50"/>
      <Unknown index="65" dependencies="1 33 34 35 36 37 38 39 40 41"/>
      <Unknown index="66" dependencies="1 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="67" dependencies="1 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="68" dependencies="1 33 34 35 36 37 38 39 40 41"/>
    </Outputs>
    <Derivatives>
      <Unknown index="42" dependencies="42"/>
      <Unknown index="43" dependencies="43"/>
      <Unknown index="44" dependencies="44"/>
      <Unknown index="45" dependencies="45"/>
      <Unknown index="46" dependencies="46"/>
      <Unknown index="47" dependencies="47"/>
      <Unknown index="48" dependencies="48"/>
      <Unknown index="49" dependencies="49"/>
      <Unknown index="50" dependencies="50"/>
      <Unknown index="51" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="52" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="53" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="54" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="55" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="56" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="57" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="58" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="59" dependencies="1 2 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
      <Unknown index="63"/>
      <Unknown index="64"/>
      <Unknown index="65"/>
      <Unknown index="66"/>
      <Unknown index="67"/>
      <Unknown index="68"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
