<!-- kr5sim scene: the KR5 Arc on a floor, with lights, sky and a camera framing the paper's paths. -->
<mujoco model="kr5_arc scene">
  <include file="kr5_arc.xml"/>

  <statistic center="0.5 0 0.7" extent="1.6"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="-140" elevation="-20"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
      reflectance="0.2"/>
  </asset>

  <worldbody>
    <light pos="0.5 -1 3" dir="0 0.3 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane"/>
    <!-- Looks at (0.62, 0, 0.8) m from the front right, 2.17 m away: the arm, the line and the
         circle fill the frame. -->
    <camera name="overview" pos="2.0 -1.5 1.55" xyaxes="0.7359 0.6771 0 -0.2338 0.2541 0.9385"
      fovy="45"/>
  </worldbody>
</mujoco>
