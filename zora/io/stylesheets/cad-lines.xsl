<?xml version="1.0" encoding="UTF-8"?>
<!-- A command script that draws every spring as a line in Rhino or AutoCAD:
     one "_Line x,y,z x,y,z" per spring. Run it with Rhino's ReadCommandFile or
     AutoCAD's SCRIPT command. -->
<xsl:stylesheet version="1.0" xmlns:xsl="http://www.w3.org/1999/XSL/Transform"
                xmlns:str="http://exslt.org/strings" extension-element-prefixes="str">
  <xsl:output method="text" encoding="UTF-8"/>
  <xsl:key name="by-id" match="component" use="@id"/>

  <xsl:template name="xyz">
    <xsl:param name="text"/>
    <xsl:value-of select="translate(normalize-space($text), ' ', ',')"/>
  </xsl:template>

  <xsl:template match="/">
    <xsl:for-each select="//component[@type='zora.Spring']">
      <xsl:variable name="a" select="key('by-id', @a)/@position"/>
      <xsl:variable name="b" select="key('by-id', @b)/@position"/>
      <xsl:if test="$a and $b">
        <xsl:text>_Line </xsl:text>
        <xsl:call-template name="xyz"><xsl:with-param name="text" select="$a"/></xsl:call-template>
        <xsl:text> </xsl:text>
        <xsl:call-template name="xyz"><xsl:with-param name="text" select="$b"/></xsl:call-template>
        <xsl:text>&#10;</xsl:text>
      </xsl:if>
    </xsl:for-each>
    <xsl:for-each select="//component[@type='zora.SpringGroup']">
      <xsl:variable name="points" select="str:tokenize(key('by-id', @nodes)/array[@name='positions'], '&#10;')"/>
      <xsl:for-each select="str:tokenize(array[@name='pairs'], '&#10;')">
        <xsl:variable name="i" select="number(substring-before(normalize-space(.), ' ')) + 1"/>
        <xsl:variable name="j" select="number(substring-after(normalize-space(.), ' ')) + 1"/>
        <xsl:text>_Line </xsl:text>
        <xsl:call-template name="xyz"><xsl:with-param name="text" select="$points[$i]"/></xsl:call-template>
        <xsl:text> </xsl:text>
        <xsl:call-template name="xyz"><xsl:with-param name="text" select="$points[$j]"/></xsl:call-template>
        <xsl:text>&#10;</xsl:text>
      </xsl:for-each>
    </xsl:for-each>
  </xsl:template>
</xsl:stylesheet>
