// tree.inc -- the attractor as a tree standing in a field (POV-Ray 3.7).
//
// Pieces (the points produced last by map k) are coloured by their role:
// a trunk piece (MapRole[k] = 0) is bark brown and drawn with somewhat
// thicker spheres, crown pieces are greens of slightly different hue with a
// fine dappled variation.  If no piece is a trunk, the pieces take an autumn
// palette instead.  The tree stands on a meadow at BoundsMin.y, lit by a
// warm sun that throws its shadow on the ground, under a blue sky.
// A 3-D tree is seen from a little above (CameraElevation) so that the ground
// and its shadow show its depth, and its crown takes less ambient light so
// that the leaves in its own shadow are darker.  With an orbiting camera
// (CameraOrbit, CameraAngle) the sun and the sky light turn with the camera,
// so the tree is lit from the same side of the picture at every angle, while
// the meadow stays put and slides past.
//
// Needs from the frame file: BoundsMin, BoundsMax, MapCount, MapRole,
// PointRadius, DataFile (spheres data: PieceSize, Piece); Dimension,
// CameraOrbit and CameraAngle are used if present.
// Nothing in this file is random (hard sun shadows, fixed procedural
// patterns), so equal input gives equal pixels.
//
// Options (declare before the include to override): TreeMargin (0.08),
// TreeMinPixels (0.6: smallest crown sphere radius in pixels),
// TreeTrunkScale (2.5: trunk sphere radius / crown sphere radius),
// TreeTrunkPixels (1.2: smallest trunk sphere radius in pixels),
// TreeShade3D (0.55: a 3-D tree's share of the ambient light), CameraElevation
// (8: degrees a 3-D tree's camera looks down).
//
// Recommended flags: +FN -D -GA +Q9 +A0.3 +AM1 +R2 -J +WT1 +L<scenes dir>

#version 3.7;
#include "common.inc"

global_settings {
  assumed_gamma 1.0
  max_trace_level 4
  adc_bailout 0.01
  ambient_light rgb 1
}

#ifndef (TreeMargin) #declare TreeMargin = 0.08; #end
// A 3-D tree (or an orbiting camera) is seen from a little above, so the
// ground and the shadow on it show the tree's depth.
#ifndef (CameraElevation) #declare CameraElevation = 8; #end
IFS_Camera(TreeMargin)

#declare Tr_CamLoc = IFS_CameraLocation(TreeMargin);
#declare Tr_D      = vlength(Tr_CamLoc - IFS_Center);
#declare Tr_E      = IFS_Extent;
#declare Tr_GroundY = IFS_Lo.y;

// ----------------------------------------------------------------- sky ---
// Sun from the upper left, slightly in front of the tree, so the shadow
// falls behind it to the right, where the camera can see it on the ground.
#declare Tr_SunDir = vnormalize(<-0.55, 0.78, -0.42>);

sky_sphere {
  pigment {
    // hazy pale blue at the horizon -> clear blue higher up
    function { min(max(y * 3.2, 0), 1) }
    color_map {
      [0.00 rgb IFS_Lin(<0.74, 0.84, 0.94>)]
      [0.20 rgb IFS_Lin(<0.54, 0.71, 0.92>)]
      [0.55 rgb IFS_Lin(<0.35, 0.57, 0.88>)]
      [1.00 rgb IFS_Lin(<0.22, 0.43, 0.80>)]
    }
  }
}

// The sun: parallel light, warm white, hard shadows (sun shadows are sharp).
light_source {
  IFS_Center + IFS_Turned(Tr_SunDir) * 20 * Tr_D
  color rgb <1.00, 0.93, 0.80> * 1.35
  parallel
  point_at IFS_Center
}
// Sky light: a weak, cool, shadowless fill from above and in front.
light_source {
  IFS_Center + IFS_Turned(<0.3, 1.0, -0.8>) * 10 * Tr_D
  color rgb <0.55, 0.66, 0.85> * 0.30
  shadowless
}

// Haze near the horizon only (ground fog thinning with height, so the sky
// overhead keeps its blue), scaled to the scene.
fog {
  fog_type 2
  distance 6 * Tr_D
  fog_offset Tr_GroundY
  fog_alt 0.25 * Tr_E
  color rgb IFS_Lin(<0.76, 0.84, 0.92>)
}

// -------------------------------------------------------------- ground ---
plane {
  y, Tr_GroundY
  texture {
    pigment {
      bozo
      color_map {
        [0.00 rgb IFS_Lin(<0.47, 0.53, 0.24>)]
        [0.35 rgb IFS_Lin(<0.58, 0.61, 0.31>)]
        [0.65 rgb IFS_Lin(<0.67, 0.64, 0.37>)]
        [1.00 rgb IFS_Lin(<0.56, 0.51, 0.30>)]
      }
      turbulence 0.5
      scale 0.35 * Tr_E
    }
    normal { bumps 0.12 scale 0.02 * Tr_E }
    finish { ambient 0.12 diffuse 0.80 specular 0 }
  }
}

// ---------------------------------------------------------------- tree ---
#ifndef (PointRadius)     #declare PointRadius = 0.004 * Tr_E; #end
#ifndef (TreeMinPixels)   #declare TreeMinPixels = 0.6; #end
#ifndef (TreeTrunkScale)  #declare TreeTrunkScale = 2.5; #end    // trunk sphere radius / crown radius
#ifndef (TreeTrunkPixels) #declare TreeTrunkPixels = 1.2; #end   // ... and at least this many pixels
#ifndef (TreeShade3D)     #declare TreeShade3D = 0.55; #end      // a 3-D tree's share of the ambient light

#declare Tr_Radius = IFS_VisibleRadius(PointRadius, TreeMargin, TreeMinPixels);

// MapRole[k] is 1 for an ordinary piece and goes continuously down to 0 for a
// trunk (a near-singular map), so a piece that becomes a trunk during the
// morph turns from leaf to bark gradually.  Everything below follows the
// role continuously: colour, sphere radius, and the crown palette (greens
// when the attractor has a trunk, autumn colours when it has none).
#ifndef (MapCount) #declare MapCount = 0; #end
#ifndef (MapRole)  #declare MapRole = array[1] {1}; #end
#declare Tr_Count = min(MapCount, dimension_size(MapRole, 1));
#declare Tr_Role = array[max(Tr_Count, 1)];
#declare Tr_Treeness = 0;                  // 1 - the smallest role
#declare Tr_K = 0;
#while (Tr_K < Tr_Count)
  #declare Tr_Role[Tr_K] = min(max(MapRole[Tr_K], 0), 1);
  #declare Tr_Treeness = max(Tr_Treeness, 1 - Tr_Role[Tr_K]);
  #declare Tr_K = Tr_K + 1;
#end

// Trunk-like pieces (role < 1) are drawn with thicker spheres: at most
// TreeMaxTrunks pieces (those with the smallest roles) get a trunk radius.
// The data file sets PointRadius to PieceRadius[k] before the spheres of
// piece k, so one reading of it gives every piece its own radius.
#ifndef (TreeMaxTrunks) #declare TreeMaxTrunks = 2; #end
#declare Tr_TrunkR = IFS_VisibleRadius(Tr_Radius * TreeTrunkScale, TreeMargin, TreeTrunkPixels);
#declare Tr_IsThick = array[max(Tr_Count, 1)];
#declare PieceRadius = array[max(MapCount, Tr_Count, 1)];
#declare Tr_K = 0;
#while (Tr_K < dimension_size(PieceRadius, 1))
  #if (Tr_K < Tr_Count) #declare Tr_IsThick[Tr_K] = 0; #end
  #declare PieceRadius[Tr_K] = Tr_Radius;
  #declare Tr_K = Tr_K + 1;
#end
#declare Tr_Pass = 0;
#while (Tr_Pass < TreeMaxTrunks)
  // the piece with the smallest role not yet thickened
  #declare Tr_Pick = -1;
  #declare Tr_K = 0;
  #while (Tr_K < Tr_Count)
    #if (Tr_IsThick[Tr_K] = 0 & Tr_Role[Tr_K] < 0.999)
      #if (Tr_Pick < 0)
        #declare Tr_Pick = Tr_K;
      #else
        #if (Tr_Role[Tr_K] < Tr_Role[Tr_Pick]) #declare Tr_Pick = Tr_K; #end
      #end
    #end
    #declare Tr_K = Tr_K + 1;
  #end
  #if (Tr_Pick >= 0)
    #declare PieceRadius[Tr_Pick] = Tr_TrunkR + (Tr_Radius - Tr_TrunkR) * Tr_Role[Tr_Pick];
    #declare Tr_IsThick[Tr_Pick] = 1;
    #declare Tr_Pass = Tr_Pass + 1;
  #else
    #declare Tr_Pass = TreeMaxTrunks;
  #end
#end

#declare PointRadius = Tr_Radius;    // for data that do not read PieceRadius
#include DataFile
#undef PieceRadius
#declare PointRadius = Tr_Radius;

// Bark and leaves share one texture whose colour C already blends between
// them by role; the dappled variation is finer and stronger on bark.
#macro Tr_Texture(C, Role)
  texture {
    pigment {
      bozo
      color_map {
        [0.00 rgb C * 0.70]
        [0.45 rgb C]
        [0.80 rgb C * 1.18]
        [1.00 rgb (C * 1.25 + <0.03, 0.03, 0> * Role)]
      }
      scale (0.02 + 0.01 * Role) * Tr_E
    }
    #if (IFS_Solid)
    // A 3-D crown: less ambient light, so the leaves its own shadow falls on
    // are darker and its depth reads.
    finish { ambient (0.10 + 0.12 * Role) * TreeShade3D diffuse 0.78 specular 0.05 + 0.03 * Role roughness 0.05 }
    #else
    finish { ambient 0.10 + 0.12 * Role diffuse 0.78 specular 0.05 + 0.03 * Role roughness 0.05 }
    #end
  }
#end

#declare Tr_K = 0;
#while (Tr_K < min(Tr_Count, dimension_size(PieceSize, 1)))
  #if (PieceSize[Tr_K] > 0)
    #local Tr_Leaf = IFS_AutumnColor(Tr_K, Tr_Count) * (1 - Tr_Treeness)
                   + IFS_GreenColor(Tr_K, Tr_Count) * Tr_Treeness;
    #local Tr_C = IFS_BarkColor * (1 - Tr_Role[Tr_K]) + Tr_Leaf * Tr_Role[Tr_K];
    object { Piece[Tr_K] Tr_Texture(Tr_C, Tr_Role[Tr_K]) }
  #end
  #declare Tr_K = Tr_K + 1;
#end
