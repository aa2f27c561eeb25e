<?xml version="1.0" encoding="UTF-8"?>
<!-- The same style for hosts that read SLD: SLD has no expression for a per-word colour, so
     it carries the base fill; QGIS reads the QML. -->
<StyledLayerDescriptor xmlns="http://www.opengis.net/sld" xsi:schemaLocation="http://www.opengis.net/sld http://schemas.opengis.net/sld/1.1.0/StyledLayerDescriptor.xsd" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" version="1.1.0" xmlns:xlink="http://www.w3.org/1999/xlink" xmlns:ogc="http://www.opengis.net/ogc" xmlns:se="http://www.opengis.net/se">
 <NamedLayer>
  <se:Name>{{layer}}</se:Name>
  <UserStyle>
   <se:Name>{{layer}}</se:Name>
   <se:FeatureTypeStyle>
    <se:Rule>
     <se:Name>Single symbol</se:Name>
     <se:PolygonSymbolizer>
      <se:Fill>
       <se:SvgParameter name="fill">{{fill_hex}}</se:SvgParameter>
       <se:SvgParameter name="fill-opacity">{{fill_opacity}}</se:SvgParameter>
      </se:Fill>
      <se:Stroke>
       <se:SvgParameter name="stroke">{{outline_hex}}</se:SvgParameter>
       <se:SvgParameter name="stroke-width">{{outline_width_px}}</se:SvgParameter>
       <se:SvgParameter name="stroke-linejoin">bevel</se:SvgParameter>
      </se:Stroke>
     </se:PolygonSymbolizer>
    </se:Rule>
   </se:FeatureTypeStyle>
  </UserStyle>
 </NamedLayer>
</StyledLayerDescriptor>
