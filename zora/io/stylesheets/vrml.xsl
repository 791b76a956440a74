<?xml version="1.0" encoding="UTF-8"?>
<!-- A VRML97 scene: particles as small boxes, springs as lines (IndexedLineSet). -->
<xsl:stylesheet version="1.0" xmlns:xsl="http://www.w3.org/1999/XSL/Transform"
                xmlns:str="http://exslt.org/strings" extension-element-prefixes="str">
  <xsl:output method="text" encoding="UTF-8"/>
  <xsl:key name="by-id" match="component" use="@id"/>

  <xsl:template name="box">
    <xsl:param name="xyz"/>
    <xsl:value-of select="concat('Transform { translation ', normalize-space($xyz),
      ' children Shape { geometry Box { size 0.05 0.05 0.05 } } }&#10;')"/>
  </xsl:template>

  <xsl:template match="/">
    <xsl:text>#VRML V2.0 utf8&#10;</xsl:text>
    <xsl:for-each select="//component[@type='zora.Particle']">
      <xsl:call-template name="box"><xsl:with-param name="xyz" select="@position"/></xsl:call-template>
    </xsl:for-each>
    <xsl:for-each select="//component[@type='zora.ParticleGroup']">
      <xsl:for-each select="str:tokenize(array[@name='positions'], '&#10;')">
        <xsl:call-template name="box"><xsl:with-param name="xyz" select="."/></xsl:call-template>
      </xsl:for-each>
    </xsl:for-each>
    <!-- single springs between single particles -->
    <xsl:for-each select="//component[@type='zora.Spring']">
      <xsl:variable name="a" select="key('by-id', @a)/@position"/>
      <xsl:variable name="b" select="key('by-id', @b)/@position"/>
      <xsl:if test="$a and $b">
        <xsl:value-of select="concat('Shape { geometry IndexedLineSet { coord Coordinate { point [ ',
          normalize-space($a), ', ', normalize-space($b), ' ] } coordIndex [ 0, 1, -1 ] } }&#10;')"/>
      </xsl:if>
    </xsl:for-each>
    <!-- spring groups: the nodes' positions as coordinates, the pairs as indices -->
    <xsl:for-each select="//component[@type='zora.SpringGroup']">
      <xsl:variable name="nodes" select="key('by-id', @nodes)"/>
      <xsl:text>Shape { geometry IndexedLineSet { coord Coordinate { point [ </xsl:text>
      <xsl:for-each select="str:tokenize($nodes/array[@name='positions'], '&#10;')">
        <xsl:value-of select="concat(normalize-space(.), ', ')"/>
      </xsl:for-each>
      <xsl:text>] } coordIndex [ </xsl:text>
      <xsl:for-each select="str:tokenize(array[@name='pairs'], '&#10;')">
        <xsl:value-of select="concat(translate(normalize-space(.), ' ', ','), ', -1, ')"/>
      </xsl:for-each>
      <xsl:text>] } }&#10;</xsl:text>
    </xsl:for-each>
  </xsl:template>
</xsl:stylesheet>
