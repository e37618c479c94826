<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Nath &amp; Ghosh four-bar" guid="{167a6e06-e007-713e-d1ff-198d12803a6b}" description="Kineto-elastodynamic model (isoparametric Timoshenko beams, global elastic dofs) of Nath &amp; Ghosh four-bar, driven by a prescribed crank angle (inputs angle, speed, acceleration; output: driving torque). Four-bar linkage of Nath &amp; Ghosh (Mech. Mach. Theory 15(3), 1980) with a flywheel on the rocker&apos;s output shaft: the benchmark of the isoparametric KED method." version="0.1.0" generationTool="ked-fmu 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="FourBarKED" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>
  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000.0"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit s="-2" rad="1"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="Pa">
      <BaseUnit kg="1" m="-1" s="-2"/>
      <DisplayUnit name="MPa" factor="1e-6"/>
    </Unit>
    <Unit name="kg/m3">
      <BaseUnit kg="1" m="-3"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Calls that return fmi2Error or fmi2Fatal, with the reason (always logged)"/>
    <Category name="logStatusWarning" description="Calls that return fmi2Warning or fmi2Discard, with the reason (always logged)"/>
    <Category name="logEvents" description="Messages of the model and state transitions of the instance"/>
    <Category name="logAll" description="Every FMI function call with its arguments"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="1.0" tolerance="1e-6" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="crank.angle" valueReference="0" description="Crank angle from the ground line (A to D), counter-clockwise positive, at the start of the step" causality="input" variability="continuous">
      <Real unit="rad" displayUnit="deg" start="0.0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="crank.speed" valueReference="1" description="Crank angular speed at the start of the step" causality="input" variability="continuous">
      <Real unit="rad/s" displayUnit="rpm" min="-10000.0" max="10000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="crank.acceleration" valueReference="2" description="Crank angular acceleration, constant over the step" causality="input" variability="continuous">
      <Real unit="rad/s2" min="-100000000.0" max="100000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="crank.torque" valueReference="3" description="Driving torque the driver applies to the crank (reaction of the prescribed crank rotation, elastic forces included), counter-clockwise positive" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="rocker.midspan.deflection" valueReference="4" description="Transverse deflection of rocker.midspan relative to the chord through the deformed ends of link rocker, along its local y" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="rocker.midspan.stress" valueReference="5" description="Outer-fibre bending stress at rocker.midspan (E c dpsi/dx), &gt; 0 for tension in the fibre on the local -y side" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="rocker.midspan.bending_moment" valueReference="6" description="Bending moment EI dpsi/dx at rocker.midspan" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="rocker.midspan.axial_force" valueReference="7" description="Axial force EA du/dx at rocker.midspan, tension positive" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="coupler.midspan.deflection" valueReference="8" description="Transverse deflection of coupler.midspan relative to the chord through the deformed ends of link coupler, along its local y" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="coupler.midspan.stress" valueReference="9" description="Outer-fibre bending stress at coupler.midspan (E c dpsi/dx), &gt; 0 for tension in the fibre on the local -y side" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="coupler.midspan.bending_moment" valueReference="10" description="Bending moment EI dpsi/dx at coupler.midspan" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="coupler.midspan.axial_force" valueReference="11" description="Axial force EA du/dx at coupler.midspan, tension positive" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="joint.A.x" valueReference="12" description="Global X of joint A, rigid plus elastic (for animation)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="joint.A.y" valueReference="13" description="Global Y of joint A, rigid plus elastic (for animation)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="joint.B.x" valueReference="14" description="Global X of joint B, rigid plus elastic (for animation)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="joint.B.y" valueReference="15" description="Global Y of joint B, rigid plus elastic (for animation)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="joint.C.x" valueReference="16" description="Global X of joint C, rigid plus elastic (for animation)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="joint.C.y" valueReference="17" description="Global Y of joint C, rigid plus elastic (for animation)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="joint.D.x" valueReference="18" description="Global X of joint D, rigid plus elastic (for animation)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="joint.D.y" valueReference="19" description="Global Y of joint D, rigid plus elastic (for animation)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="energy.kinetic" valueReference="20" description="Kinetic energy of the whole motion, rigid plus elastic" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="energy.strain" valueReference="21" description="Elastic strain energy" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="energy.driver_work" valueReference="22" description="Work done by the driving torque since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="energy.damping_work" valueReference="23" description="Work done against structural damping since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="crank.length" valueReference="24" description="Length of link crank between its joints" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="1000.0" start="0.3048"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="coupler.length" valueReference="25" description="Length of link coupler between its joints" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="1000.0" start="0.9144"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="rocker.length" valueReference="26" description="Length of link rocker between its joints" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="1000.0" start="0.762"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="ground.length" valueReference="27" description="Distance between the ground pivots A and D" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="1000.0" start="0.9144"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="material.E" valueReference="28" description="Young&apos;s modulus of aluminium" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" displayUnit="MPa" max="1e16" start="70300000000.0"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="material.G" valueReference="29" description="Shear modulus of aluminium" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" displayUnit="MPa" max="1e16" start="27120000000.0"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="material.rho" valueReference="30" description="Density of aluminium" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/m3" max="100000.0" start="2796.0"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="section.width" valueReference="31" description="Out-of-plane width of the rectangular section square" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="10.0" start="0.0254"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="section.height" valueReference="32" description="In-plane height (bending depth) of the rectangular section square" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="10.0" start="0.0254"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="flywheel.inertia" valueReference="33" description="Moment of inertia of flywheel turning with link rocker at joint D" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0.0" max="1000000.0" start="0.08065"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="mesh.elements_per_link" valueReference="34" description="Number of 3-node isoparametric Timoshenko elements on every link and beam (12 in the FMUs `ked export` builds: peak stresses within 1 % of the mesh-converged ones; 1 with model.level = 0: the seed&apos;s 18-dof model of the four-bar)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="512" start="12"/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="damping.alpha" valueReference="35" description="Rayleigh mass-proportional damping coefficient: C = alpha M + beta K" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1/s" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 37 -->
    <ScalarVariable name="damping.beta" valueReference="36" description="Rayleigh stiffness-proportional damping coefficient: C = alpha M + beta K" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="1.0" start="0.00014"/>
    </ScalarVariable>
    <!-- 38 -->
    <ScalarVariable name="gravity.x" valueReference="37" description="Gravitational acceleration, global X component" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="-10000.0" max="10000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 39 -->
    <ScalarVariable name="gravity.y" valueReference="38" description="Gravitational acceleration, global Y component" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="-10000.0" max="10000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 40 -->
    <ScalarVariable name="solver.max_step" valueReference="39" description="Largest integration sub-step; every communication step is cut into equal sub-steps no longer than this" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="1e-7" max="1.0" start="0.0001"/>
    </ScalarVariable>
    <!-- 41 -->
    <ScalarVariable name="model.level" valueReference="40" description="Model level: 0 linear (the seed&apos;s KED equation), 1 stiffened (plus the geometric stiffness of the kineto-static axial forces), 2 exact (geometrically exact beams)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="1"/>
    </ScalarVariable>
    <!-- 42 -->
    <ScalarVariable name="init.steady_state" valueReference="41" description="Start in the periodic steady state of the initial crank speed (true) or quasi-statically: the kineto-static deflection, moving along with the crank (false)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- 43 -->
    <ScalarVariable name="mesh.dofs" valueReference="42" description="Number of elastic degrees of freedom (generalized coordinates) of the model" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- 44 -->
    <ScalarVariable name="rocker.midspan.shear_force" valueReference="43" description="Transverse shear force kGA (dv/dx - psi) at rocker.midspan: the local-y force of the part of link rocker beyond the point on the part before it (dM/dx = -V)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 45 -->
    <ScalarVariable name="rocker.midspan.stress_minus_y" valueReference="44" description="Normal stress N/A + M c/I in the outer fibre on the local -y side at rocker.midspan, tension positive (with N = 0 it equals rocker.midspan.stress)" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 46 -->
    <ScalarVariable name="rocker.midspan.stress_plus_y" valueReference="45" description="Normal stress N/A - M c/I in the outer fibre on the local +y side at rocker.midspan, tension positive" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 47 -->
    <ScalarVariable name="rocker.midspan.stress_max_abs" valueReference="46" description="Largest magnitude of the two outer-fibre stresses at rocker.midspan, |N/A| + |M| c/I" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 48 -->
    <ScalarVariable name="coupler.midspan.shear_force" valueReference="47" description="Transverse shear force kGA (dv/dx - psi) at coupler.midspan: the local-y force of the part of link coupler beyond the point on the part before it (dM/dx = -V)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 49 -->
    <ScalarVariable name="coupler.midspan.stress_minus_y" valueReference="48" description="Normal stress N/A + M c/I in the outer fibre on the local -y side at coupler.midspan, tension positive (with N = 0 it equals coupler.midspan.stress)" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 50 -->
    <ScalarVariable name="coupler.midspan.stress_plus_y" valueReference="49" description="Normal stress N/A - M c/I in the outer fibre on the local +y side at coupler.midspan, tension positive" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 51 -->
    <ScalarVariable name="coupler.midspan.stress_max_abs" valueReference="50" description="Largest magnitude of the two outer-fibre stresses at coupler.midspan, |N/A| + |M| c/I" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 52 -->
    <ScalarVariable name="joint.A.reaction.x" valueReference="51" description="Global X component of the bearing force the mechanism exerts on the ground at pivot A" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 53 -->
    <ScalarVariable name="joint.A.reaction.y" valueReference="52" description="Global Y component of the bearing force the mechanism exerts on the ground at pivot A" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 54 -->
    <ScalarVariable name="joint.B.reaction.x" valueReference="53" description="Global X component of the force the pin of joint B exerts on link crank (the other link takes the negative)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 55 -->
    <ScalarVariable name="joint.B.reaction.y" valueReference="54" description="Global Y component of the force the pin of joint B exerts on link crank (the other link takes the negative)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 56 -->
    <ScalarVariable name="joint.C.reaction.x" valueReference="55" description="Global X component of the force the pin of joint C exerts on link coupler (the other link takes the negative)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 57 -->
    <ScalarVariable name="joint.C.reaction.y" valueReference="56" description="Global Y component of the force the pin of joint C exerts on link coupler (the other link takes the negative)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 58 -->
    <ScalarVariable name="joint.D.reaction.x" valueReference="57" description="Global X component of the bearing force the mechanism exerts on the ground at pivot D" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 59 -->
    <ScalarVariable name="joint.D.reaction.y" valueReference="58" description="Global Y component of the bearing force the mechanism exerts on the ground at pivot D" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 60 -->
    <ScalarVariable name="init.stability_check" valueReference="59" description="With init.steady_state: estimate the periodic state&apos;s largest Floquet multipliers and warn if it is parametrically unstable (true), or skip the estimate (false: for design studies whose cases are known to be stable; at the default mesh a case of the tolerance study then costs 0.3 to 0.5 s instead of 1.6 to 2.4 s)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 61 -->
    <ScalarVariable name="solver.integrator" valueReference="60" description="Time integrator: 0 Newmark&apos;s average acceleration (no numerical damping, second order), 1 generalized-alpha (damps the modes near the sub-step&apos;s Nyquist frequency by solver.rho_inf, e.g. those of an undamped model, which Newmark leaves undamped; of the first order where damping dominates), 2 automatic (as 0 here)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="0"/>
    </ScalarVariable>
    <!-- 62 -->
    <ScalarVariable name="solver.rho_inf" valueReference="61" description="Spectral radius at infinite frequency of generalized-alpha (solver.integrator = 1, or 2 where it takes generalized-alpha), between 0 and 1: 1 is Newmark&apos;s average acceleration, lower values damp the unresolved modes more" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.9"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies="1 2 3" dependenciesKind="dependent dependent dependent"/>
      <Unknown index="5" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="6" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="7" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="8" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="9" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="10" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="11" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="12" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="13" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="14" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="15" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="16" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="17" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="18" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="19" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="20" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="21" dependencies="1 2" dependenciesKind="dependent dependent"/>
      <Unknown index="22" dependencies="1 2" dependenciesKind="dependent dependent"/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="43" dependencies=""/>
      <Unknown index="44" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="45" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="46" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="47" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="48" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="49" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="50" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="51" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="52" dependencies="1 2" dependenciesKind="dependent dependent"/>
      <Unknown index="53" dependencies="1 2" dependenciesKind="dependent dependent"/>
      <Unknown index="54" dependencies="1 2" dependenciesKind="dependent dependent"/>
      <Unknown index="55" dependencies="1 2" dependenciesKind="dependent dependent"/>
      <Unknown index="56" dependencies="1 2" dependenciesKind="dependent dependent"/>
      <Unknown index="57" dependencies="1 2" dependenciesKind="dependent dependent"/>
      <Unknown index="58" dependencies="1 2" dependenciesKind="dependent dependent"/>
      <Unknown index="59" dependencies="1 2" dependenciesKind="dependent dependent"/>
    </Outputs>
    <InitialUnknowns>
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
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
