<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE cables SYSTEM "../../../templates/cables.dtd">
<!-- cablekit's spatial-8 example with its anchors referenced to the centre of mass; a second cable set with the exits 25 % wider in x and y. -->
<cables default_cable_set="crossed">
  <cable_set id="crossed">
    <cable_ideal name="1" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>-2.0 -1.5 3.0</location></attachment>
        <attachment><link>1</link><location>-0.21000000000000002 0.16999999999999998 0.07</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="2" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>2.0 -1.5 3.0</location></attachment>
        <attachment><link>1</link><location>0.19 0.16999999999999998 0.07</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="3" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>2.0 1.5 3.0</location></attachment>
        <attachment><link>1</link><location>0.19 -0.13 0.07</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="4" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>-2.0 1.5 3.0</location></attachment>
        <attachment><link>1</link><location>-0.21000000000000002 -0.13 0.07</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="5" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>-2.0 -1.5 0.0</location></attachment>
        <attachment><link>1</link><location>-0.21000000000000002 0.16999999999999998 -0.13</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="6" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>2.0 -1.5 0.0</location></attachment>
        <attachment><link>1</link><location>0.19 0.16999999999999998 -0.13</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="7" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>2.0 1.5 0.0</location></attachment>
        <attachment><link>1</link><location>0.19 -0.13 -0.13</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="8" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>-2.0 1.5 0.0</location></attachment>
        <attachment><link>1</link><location>-0.21000000000000002 -0.13 -0.13</location></attachment>
      </attachments>
    </cable_ideal>
  </cable_set>
  <cable_set id="wide">
    <cable_ideal name="1" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>-2.5 -1.875 3.0</location></attachment>
        <attachment><link>1</link><location>-0.21000000000000002 0.16999999999999998 0.07</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="2" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>2.5 -1.875 3.0</location></attachment>
        <attachment><link>1</link><location>0.19 0.16999999999999998 0.07</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="3" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>2.5 1.875 3.0</location></attachment>
        <attachment><link>1</link><location>0.19 -0.13 0.07</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="4" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>-2.5 1.875 3.0</location></attachment>
        <attachment><link>1</link><location>-0.21000000000000002 -0.13 0.07</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="5" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>-2.5 -1.875 0.0</location></attachment>
        <attachment><link>1</link><location>-0.21000000000000002 0.16999999999999998 -0.13</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="6" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>2.5 -1.875 0.0</location></attachment>
        <attachment><link>1</link><location>0.19 0.16999999999999998 -0.13</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="7" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>2.5 1.875 0.0</location></attachment>
        <attachment><link>1</link><location>0.19 -0.13 -0.13</location></attachment>
      </attachments>
    </cable_ideal>
    <cable_ideal name="8" attachment_reference="com">
      <properties><force_min>5.0</force_min><force_max>500</force_max></properties>
      <attachments>
        <attachment><link>0</link><location>-2.5 1.875 0.0</location></attachment>
        <attachment><link>1</link><location>-0.21000000000000002 -0.13 -0.13</location></attachment>
      </attachments>
    </cable_ideal>
  </cable_set>
</cables>
