<?xml version="1.0" encoding="UTF-8"?>
<!-- rcr-sumo's polyconvert typemap for OpenStreetMap.

     Every polygon type written is a semantic label key of rcr_sumo.maps.semantic_map.Label:
     "grass" (open ground a pedestrian could cross: lawns, parks, meadows) or "building".
     Anything not listed here is not imported (polyconvert runs with discard-by-default). Deliberately left out: natural=scrub and
     natural=wood (bushes and trees are not walkable lawn), landuse=forest, flowerbeds,
     water, parking lots (paved, but neither sidewalk nor road).
     An id "key.value" matches that tag; an id "key" alone matches every value of the key.
-->
<polygonTypes>
    <polygonType id="landuse.grass"             name="grass"    color="0.55,0.77,0.42" layer="-2" fill="true" discard="false"/>
    <polygonType id="landuse.meadow"            name="grass"    color="0.55,0.77,0.42" layer="-2" fill="true" discard="false"/>
    <polygonType id="landuse.village_green"     name="grass"    color="0.55,0.77,0.42" layer="-2" fill="true" discard="false"/>
    <polygonType id="landuse.recreation_ground" name="grass"    color="0.55,0.77,0.42" layer="-2" fill="true" discard="false"/>
    <polygonType id="leisure.park"              name="grass"    color="0.55,0.77,0.42" layer="-2" fill="true" discard="false"/>
    <polygonType id="leisure.garden"            name="grass"    color="0.55,0.77,0.42" layer="-2" fill="true" discard="false"/>
    <polygonType id="leisure.common"            name="grass"    color="0.55,0.77,0.42" layer="-2" fill="true" discard="false"/>
    <polygonType id="natural.grassland"         name="grass"    color="0.55,0.77,0.42" layer="-2" fill="true" discard="false"/>
    <polygonType id="building"                  name="building" color="0.80,0.70,0.70" layer="-1" fill="true" discard="false"/>
</polygonTypes>
