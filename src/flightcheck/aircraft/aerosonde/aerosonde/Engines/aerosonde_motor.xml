<?xml version="1.0"?>
<!--
  The JSBSim engine that carries the Aerosonde's throttle (fcs/throttle-cmd-norm and
  fcs/throttle-pos-norm, which JSBSim's trim moves). It delivers no power itself: the electric
  motor and the propeller are computed in aerosonde.xml's "propulsion" system, as the book's
  quasi-static motor and propeller model, and applied as an external force along the thrust
  line. (JSBSim's own electric engine and propeller integrate the propeller speed; from rest,
  and in the trim's 0.5 s steps, that integration diverges for a propeller this light.)
-->
<electric_engine name="aerosonde-throttle">
  <power unit="WATTS"> 0.0 </power>
</electric_engine>
