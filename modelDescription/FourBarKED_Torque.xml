<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Nath &amp; Ghosh four-bar" guid="{219f0a91-8b32-7f27-9bb4-848530098084}" description="Kineto-elastodynamic model (isoparametric Timoshenko beams, global elastic dofs) of Nath &amp; Ghosh four-bar, driven by an input torque on the crank (outputs: crank angle, speed, acceleration). Four-bar linkage of Nath &amp; Ghosh (Mech. Mach. Theory 15(3), 1980) with a flywheel on the rocker&apos;s output shaft: the benchmark of the isoparametric KED method." version="0.1.0" generationTool="ked-fmu 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="FourBarKED_Torque" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>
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
    <ScalarVariable name="crank.torque" valueReference="0" description="Torque the drive applies to the crank, counter-clockwise positive (held over the step; with fmi2SetRealInputDerivatives it changes linearly)" causality="input" variability="continuous">
      <Real unit="N.m" min="-1000000000.0" max="1000000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="crank.angle" valueReference="1" description="Crank angle from the ground line (A to D), counter-clockwise positive" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="crank.speed" valueReference="2" description="Crank angular speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="crank.acceleration" valueReference="3" description="Crank angular acceleration" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s2"/>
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
    <ScalarVariable name="energy.driver_work" valueReference="22" description="Work done by the input torque since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="energy.damping_work" valueReference="23" description="Work done against structural damping since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="crank.angle0" valueReference="24" description="Initial crank angle" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" min="-10000000.0" max="10000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="crank.speed0" valueReference="25" description="Initial crank speed" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" displayUnit="rpm" min="-10000.0" max="10000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="crank.length" valueReference="26" description="Length of link crank between its joints" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="1000.0" start="0.3048"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="coupler.length" valueReference="27" description="Length of link coupler between its joints" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="1000.0" start="0.9144"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="rocker.length" valueReference="28" description="Length of link rocker between its joints" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="1000.0" start="0.762"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="ground.length" valueReference="29" description="Distance between the ground pivots A and D" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="1000.0" start="0.9144"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="material.E" valueReference="30" description="Young&apos;s modulus of aluminium" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" displayUnit="MPa" max="1e16" start="70300000000.0"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="material.G" valueReference="31" description="Shear modulus of aluminium" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" displayUnit="MPa" max="1e16" start="27120000000.0"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="material.rho" valueReference="32" description="Density of aluminium" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/m3" max="100000.0" start="2796.0"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="section.width" valueReference="33" description="Out-of-plane width of the rectangular section square" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="10.0" start="0.0254"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="section.height" valueReference="34" description="In-plane height (bending depth) of the rectangular section square" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" max="10.0" start="0.0254"/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="flywheel.inertia" valueReference="35" description="Moment of inertia of flywheel turning with link rocker at joint D" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0.0" max="1000000.0" start="0.08065"/>
    </ScalarVariable>
    <!-- 37 -->
    <ScalarVariable name="drive.inertia" valueReference="36" description="Moment of inertia of drive turning with link crank at joint A" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 38 -->
    <ScalarVariable name="mesh.elements_per_link" valueReference="37" description="Number of 3-node isoparametric Timoshenko elements on every link and beam (12 in the FMUs `ked export` builds: peak stresses within 1 % of the mesh-converged ones; 1 with model.level = 0: the seed&apos;s 18-dof model of the four-bar)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="512" start="12"/>
    </ScalarVariable>
    <!-- 39 -->
    <ScalarVariable name="damping.alpha" valueReference="38" description="Rayleigh mass-proportional damping coefficient: C = alpha M + beta K" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1/s" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 40 -->
    <ScalarVariable name="damping.beta" valueReference="39" description="Rayleigh stiffness-proportional damping coefficient: C = alpha M + beta K" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" max="1.0" start="0.00014"/>
    </ScalarVariable>
    <!-- 41 -->
    <ScalarVariable name="gravity.x" valueReference="40" description="Gravitational acceleration, global X component" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="-10000.0" max="10000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 42 -->
    <ScalarVariable name="gravity.y" valueReference="41" description="Gravitational acceleration, global Y component" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="-10000.0" max="10000.0" start="0.0"/>
    </ScalarVariable>
    <!-- 43 -->
    <ScalarVariable name="solver.max_step" valueReference="42" description="Largest integration sub-step; every communication step is cut into equal sub-steps no longer than this" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="1e-7" max="1.0" start="0.0001"/>
    </ScalarVariable>
    <!-- 44 -->
    <ScalarVariable name="model.level" valueReference="43" description="Model level: 0 linear (the seed&apos;s KED equation), 1 stiffened (plus the geometric stiffness of the kineto-static axial forces), 2 exact (geometrically exact beams)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="1"/>
    </ScalarVariable>
    <!-- 45 -->
    <ScalarVariable name="init.steady_state" valueReference="44" description="Start in the periodic steady state of the angle-driven model at crank.speed0 (true) or quasi-statically: kineto-static deflection of the rigid motion, no elastic velocity (false)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <!-- 46 -->
    <ScalarVariable name="mesh.dofs" valueReference="45" description="Number of elastic degrees of freedom (generalized coordinates) of the model" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- 47 -->
    <ScalarVariable name="rocker.midspan.shear_force" valueReference="46" description="Transverse shear force kGA (dv/dx - psi) at rocker.midspan: the local-y force of the part of link rocker beyond the point on the part before it (dM/dx = -V)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 48 -->
    <ScalarVariable name="rocker.midspan.stress_minus_y" valueReference="47" description="Normal stress N/A + M c/I in the outer fibre on the local -y side at rocker.midspan, tension positive (with N = 0 it equals rocker.midspan.stress)" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 49 -->
    <ScalarVariable name="rocker.midspan.stress_plus_y" valueReference="48" description="Normal stress N/A - M c/I in the outer fibre on the local +y side at rocker.midspan, tension positive" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 50 -->
    <ScalarVariable name="rocker.midspan.stress_max_abs" valueReference="49" description="Largest magnitude of the two outer-fibre stresses at rocker.midspan, |N/A| + |M| c/I" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 51 -->
    <ScalarVariable name="coupler.midspan.shear_force" valueReference="50" description="Transverse shear force kGA (dv/dx - psi) at coupler.midspan: the local-y force of the part of link coupler beyond the point on the part before it (dM/dx = -V)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 52 -->
    <ScalarVariable name="coupler.midspan.stress_minus_y" valueReference="51" description="Normal stress N/A + M c/I in the outer fibre on the local -y side at coupler.midspan, tension positive (with N = 0 it equals coupler.midspan.stress)" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 53 -->
    <ScalarVariable name="coupler.midspan.stress_plus_y" valueReference="52" description="Normal stress N/A - M c/I in the outer fibre on the local +y side at coupler.midspan, tension positive" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 54 -->
    <ScalarVariable name="coupler.midspan.stress_max_abs" valueReference="53" description="Largest magnitude of the two outer-fibre stresses at coupler.midspan, |N/A| + |M| c/I" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="MPa"/>
    </ScalarVariable>
    <!-- 55 -->
    <ScalarVariable name="joint.A.reaction.x" valueReference="54" description="Global X component of the bearing force the mechanism exerts on the ground at pivot A" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 56 -->
    <ScalarVariable name="joint.A.reaction.y" valueReference="55" description="Global Y component of the bearing force the mechanism exerts on the ground at pivot A" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 57 -->
    <ScalarVariable name="joint.B.reaction.x" valueReference="56" description="Global X component of the force the pin of joint B exerts on link crank (the other link takes the negative)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 58 -->
    <ScalarVariable name="joint.B.reaction.y" valueReference="57" description="Global Y component of the force the pin of joint B exerts on link crank (the other link takes the negative)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 59 -->
    <ScalarVariable name="joint.C.reaction.x" valueReference="58" description="Global X component of the force the pin of joint C exerts on link coupler (the other link takes the negative)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 60 -->
    <ScalarVariable name="joint.C.reaction.y" valueReference="59" description="Global Y component of the force the pin of joint C exerts on link coupler (the other link takes the negative)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 61 -->
    <ScalarVariable name="joint.D.reaction.x" valueReference="60" description="Global X component of the bearing force the mechanism exerts on the ground at pivot D" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 62 -->
    <ScalarVariable name="joint.D.reaction.y" valueReference="61" description="Global Y component of the bearing force the mechanism exerts on the ground at pivot D" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 63 -->
    <ScalarVariable name="init.stability_check" valueReference="62" description="With init.steady_state: estimate the periodic state&apos;s largest Floquet multipliers and warn if it is parametrically unstable (true), or skip the estimate (false: for design studies whose cases are known to be stable; at the default mesh a case of the tolerance study then costs 0.3 to 0.5 s instead of 1.6 to 2.4 s)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 64 -->
    <ScalarVariable name="solver.integrator" valueReference="63" description="Time integrator: 0 Newmark&apos;s average acceleration (no numerical damping, second order), 1 generalized-alpha (damps the modes near the sub-step&apos;s Nyquist frequency by solver.rho_inf, e.g. those of an undamped model, which Newmark leaves undamped; of the first order where damping dominates), 2 automatic (the default here: generalized-alpha for a crank without a rotor (drive.inertia = 0, or a rotor below 1 % of the mechanism&apos;s inertia, as the start finds it), whose root section rings at the Nyquist frequency under Newmark after every change of the torque, and Newmark for a crank with a rotor)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="2"/>
    </ScalarVariable>
    <!-- 65 -->
    <ScalarVariable name="solver.rho_inf" valueReference="64" description="Spectral radius at infinite frequency of generalized-alpha (solver.integrator = 1, or 2 where it takes generalized-alpha), between 0 and 1: 1 is Newmark&apos;s average acceleration, lower values damp the unresolved modes more" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.9"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="46" dependencies=""/>
      <Unknown index="47" dependencies=""/>
      <Unknown index="48" dependencies=""/>
      <Unknown index="49" dependencies=""/>
      <Unknown index="50" dependencies=""/>
      <Unknown index="51" dependencies=""/>
      <Unknown index="52" dependencies=""/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54" dependencies=""/>
      <Unknown index="55" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="56" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="57" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="58" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="59" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="60" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="61" dependencies="1" dependenciesKind="dependent"/>
      <Unknown index="62" dependencies="1" dependenciesKind="dependent"/>
    </Outputs>
    <InitialUnknowns>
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
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
