<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE cables SYSTEM "../../../templates/cables.dtd">
<cables default_cable_set="tutorial">
  <cable_set id="tutorial">
    <cable_linear_spring name="left" attachment_reference="joint">
      <properties><K>5.0e4</K><force_min>1.0</force_min><force_max>200</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>-1.0 0.0 1.0</location></attachment>
        <attachment><link>1</link><location>0.0 0.0 0.0</location></attachment>
      </attachments>
    </cable_linear_spring>
    <cable_linear_spring name="right" attachment_reference="joint">
      <properties><K>5.0e4</K><force_min>1.0</force_min><force_max>200</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>1.0 0.0 1.0</location></attachment>
        <attachment><link>1</link><location>0.0 0.0 0.0</location></attachment>
      </attachments>
    </cable_linear_spring>
    <cable_linear_spring name="bottom" attachment_reference="joint">
      <properties><K>5.0e4</K><force_min>1.0</force_min><force_max>200</force_max></properties>
      <attachments>
        <!-- CASPR lists the platform end first here: the order does not matter. -->
        <attachment><link>1</link><location>0.0 0.0 0.0</location></attachment>
        <attachment><link>0</link><location>0.0 0.0 -1.2</location></attachment>
      </attachments>
    </cable_linear_spring>
  </cable_set>
</cables>
