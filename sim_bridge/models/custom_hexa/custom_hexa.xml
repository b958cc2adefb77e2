<?xml version="1.0"?>
<!-- Generated from airframe/data/custom_hexa.json by sim_bridge.jsbsim_model; do not edit: run `python -m sim_bridge.jsbsim_model`. -->
<fdm_config name="custom_hexa" version="2.0" release="ALPHA">
  <fileheader>
    <author> Streamline GCS </author>
    <description> custom_hexa: hexarotor X, 1.39 kg, arm 0.171 m; rotors as external forces (lbf, set each step). </description>
  </fileheader>
  <metrics>
    <wingarea unit="M2"> 1 </wingarea>
    <wingspan unit="M"> 1 </wingspan>
    <chord unit="M"> 1 </chord>
    <htailarea unit="M2"> 0 </htailarea>
    <htailarm unit="M"> 0 </htailarm>
    <vtailarea unit="M2"> 0 </vtailarea>
    <vtailarm unit="M"> 0 </vtailarm>
      <location name="AERORP" unit="M">
        <x> -0 </x>
        <y> 0 </y>
        <z> -0 </z>
      </location>
      <location name="EYEPOINT" unit="M">
        <x> -0 </x>
        <y> 0 </y>
        <z> -0 </z>
      </location>
      <location name="VRP" unit="M">
        <x> -0 </x>
        <y> 0 </y>
        <z> -0 </z>
      </location>
  </metrics>
  <mass_balance>
    <ixx unit="KG*M2"> 0.005800476 </ixx>
    <iyy unit="KG*M2"> 0.007435476 </iyy>
    <izz unit="KG*M2"> 0.011764452 </izz>
    <ixy unit="KG*M2"> -0 </ixy>
    <ixz unit="KG*M2"> -0 </ixz>
    <iyz unit="KG*M2"> -0 </iyz>
    <emptywt unit="KG"> 1.39 </emptywt>
      <location name="CG" unit="M">
        <x> -0 </x>
        <y> 0 </y>
        <z> -0 </z>
      </location>
  </mass_balance>
  <ground_reactions>
    <contact type="STRUCTURE" name="foot1">
      <location unit="M">
        <x> -0.0848528137 </x>
        <y> 0.0848528137 </y>
        <z> -0.08 </z>
      </location>
      <static_friction> 0.9 </static_friction>
      <dynamic_friction> 0.7 </dynamic_friction>
      <spring_coeff unit="N/M"> 1251 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 33.36 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="foot2">
      <location unit="M">
        <x> -0.0848528137 </x>
        <y> -0.0848528137 </y>
        <z> -0.08 </z>
      </location>
      <static_friction> 0.9 </static_friction>
      <dynamic_friction> 0.7 </dynamic_friction>
      <spring_coeff unit="N/M"> 1251 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 33.36 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="foot3">
      <location unit="M">
        <x> 0.0848528137 </x>
        <y> 0.0848528137 </y>
        <z> -0.08 </z>
      </location>
      <static_friction> 0.9 </static_friction>
      <dynamic_friction> 0.7 </dynamic_friction>
      <spring_coeff unit="N/M"> 1251 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 33.36 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="foot4">
      <location unit="M">
        <x> 0.0848528137 </x>
        <y> -0.0848528137 </y>
        <z> -0.08 </z>
      </location>
      <static_friction> 0.9 </static_friction>
      <dynamic_friction> 0.7 </dynamic_friction>
      <spring_coeff unit="N/M"> 1251 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 33.36 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="hub1">
      <location unit="M">
        <x> -0 </x>
        <y> 0.171 </y>
        <z> -0 </z>
      </location>
      <static_friction> 0.9 </static_friction>
      <dynamic_friction> 0.7 </dynamic_friction>
      <spring_coeff unit="N/M"> 1251 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 33.36 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="hub3">
      <location unit="M">
        <x> -0.14809 </x>
        <y> -0.0855 </y>
        <z> -0 </z>
      </location>
      <static_friction> 0.9 </static_friction>
      <dynamic_friction> 0.7 </dynamic_friction>
      <spring_coeff unit="N/M"> 1251 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 33.36 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="hub6">
      <location unit="M">
        <x> 0.14809 </x>
        <y> -0.0855 </y>
        <z> -0 </z>
      </location>
      <static_friction> 0.9 </static_friction>
      <dynamic_friction> 0.7 </dynamic_friction>
      <spring_coeff unit="N/M"> 1251 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 33.36 </damping_coeff>
    </contact>
  </ground_reactions>
  <external_reactions>
    <force name="rotor1" frame="BODY">
      <location unit="M">
        <x> -0 </x>
        <y> 0.171 </y>
        <z> -0 </z>
      </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <force name="rotor2" frame="BODY">
      <location unit="M">
        <x> -0 </x>
        <y> -0.171 </y>
        <z> -0 </z>
      </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <force name="rotor3" frame="BODY">
      <location unit="M">
        <x> -0.14809 </x>
        <y> -0.0855 </y>
        <z> -0 </z>
      </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <force name="rotor4" frame="BODY">
      <location unit="M">
        <x> 0.14809 </x>
        <y> 0.0855 </y>
        <z> -0 </z>
      </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <force name="rotor5" frame="BODY">
      <location unit="M">
        <x> -0.14809 </x>
        <y> 0.0855 </y>
        <z> -0 </z>
      </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <force name="rotor6" frame="BODY">
      <location unit="M">
        <x> 0.14809 </x>
        <y> -0.0855 </y>
        <z> -0 </z>
      </location>
      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>
    </force>
    <moment name="yaw_reaction" frame="BODY">
      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>
    </moment>
  </external_reactions>
  <aerodynamics>
    <property value="0"> aero/rotor-speed-sum-rad_s </property>
    <axis name="X" frame="BODY">
      <function name="aero/force/x-rotor-drag-lbs">
        <product>
          <value> -4.04278419e-06 </value>
          <property> aero/rotor-speed-sum-rad_s </property>
          <property> velocities/u-aero-fps </property>
        </product>
      </function>
      <function name="aero/force/x-body-drag-lbs">
        <product>
          <value> -0.000243054241 </value>
          <property> velocities/u-aero-fps </property>
          <abs><property> velocities/u-aero-fps </property></abs>
        </product>
      </function>
    </axis>
    <axis name="Y" frame="BODY">
      <function name="aero/force/y-rotor-drag-lbs">
        <product>
          <value> -4.04278419e-06 </value>
          <property> aero/rotor-speed-sum-rad_s </property>
          <property> velocities/v-aero-fps </property>
        </product>
      </function>
      <function name="aero/force/y-body-drag-lbs">
        <product>
          <value> -0.000281431226 </value>
          <property> velocities/v-aero-fps </property>
          <abs><property> velocities/v-aero-fps </property></abs>
        </product>
      </function>
    </axis>
    <axis name="Z" frame="BODY">
      <function name="aero/force/z-body-drag-lbs">
        <product>
          <value> -0.000447731496 </value>
          <property> velocities/w-aero-fps </property>
          <abs><property> velocities/w-aero-fps </property></abs>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
