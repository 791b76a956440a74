<?xml version="1.0" encoding="UTF-8"?>
<!-- CSV of particle coordinates: component id, index within it, x, y, z (m).
     Single particles and particle groups alike. Copy it and adapt it. -->
<xsl:stylesheet version="1.0" xmlns:xsl="http://www.w3.org/1999/XSL/Transform"
                xmlns:str="http://exslt.org/strings" extension-element-prefixes="str">
  <xsl:output method="text" encoding="UTF-8"/>

  <xsl:template match="/">
    <xsl:text>component,index,x,y,z&#10;</xsl:text>
    <xsl:for-each select="//component[@type='zora.Particle']">
      <xsl:value-of select="concat(@id, ',0,', translate(normalize-space(@position), ' ', ','), '&#10;')"/>
    </xsl:for-each>
    <xsl:for-each select="//component[@type='zora.ParticleGroup']">
      <xsl:variable name="id" select="@id"/>
      <xsl:for-each select="str:tokenize(array[@name='positions'], '&#10;')">
        <xsl:value-of select="concat($id, ',', position() - 1, ',', translate(normalize-space(.), ' ', ','), '&#10;')"/>
      </xsl:for-each>
    </xsl:for-each>
  </xsl:template>
</xsl:stylesheet>
