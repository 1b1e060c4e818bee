// points.inc -- clean, generic shaded view of an IFS attractor (POV-Ray 3.7).
//
// Every non-empty piece (the points produced last by map k) is drawn as its
// union of spheres in its own colour from the common palette, lit by a key
// light that casts a drop shadow and a cool shadowless fill light, in front
// of a neutral slate wall that catches the shadow and carries a soft pool
// of light (darker towards the corners).  Works for 2-D (z = 0) and 3-D
// attractors alike: a 3-D one is seen from a little above (CameraElevation)
// and stands on a slate floor that catches its shadow too.  With an orbiting
// camera (CameraOrbit, CameraAngle) the lights and the wall turn with the
// camera, as on a turntable.
//
// Needs from the frame file: BoundsMin, BoundsMax, MapCount, PointRadius,
// DataFile (the spheres data, which declares PieceSize and Piece);
// Dimension is used if present.
// Nothing in this file is random (the area light has no jitter), so equal
// input gives equal pixels.
//
// Options (declare before the include to override): PointsMargin (0.08),
// PointsBackdrop (1 = wall, 0 = plain dark gradient), PointsShadow (1 hard,
// the default; 2 soft; 0 none), PointsMinPixels (0.55: smallest sphere
// radius in pixels, so thin rows of points never fall between pixel
// centres), CameraElevation (12: degrees a 3-D attractor's camera looks
// down).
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

#ifndef (PointsMargin) #declare PointsMargin = 0.08; #end
// A 3-D attractor (or an orbiting camera) is seen from a little above, so the
// floor under it and the shadow on it show its depth.
#ifndef (CameraElevation) #declare CameraElevation = 12; #end
IFS_Camera(PointsMargin)

#declare Pts_CamLoc = IFS_CameraLocation(PointsMargin);
#ifndef (Dimension) #declare Dimension = 3; #end
#declare Pts_D = vlength(Pts_CamLoc - IFS_Center);

// PointsBackdrop: 0 = dark gradient, no wall; 1 = slate wall a little behind
// the attractor that catches a soft shadow (default).
#ifndef (PointsBackdrop) #declare PointsBackdrop = 1; #end

// ------------------------------------------------------------ backdrop ---
#if (PointsBackdrop = 0)
// Dark blue-grey, a little lighter in the upper middle (a soft studio glow).
sky_sphere {
  pigment {
    function { min(max(0.5 + 1.6 * y - 0.9 * x * x, 0), 1) }
    color_map {
      [0.00 rgb IFS_Lin(<0.045, 0.050, 0.062>)]
      [0.45 rgb IFS_Lin(<0.100, 0.110, 0.135>)]
      [1.00 rgb IFS_Lin(<0.205, 0.220, 0.260>)]
    }
  }
  #ifdef (CameraOrbit) rotate -y * CameraAngle #end   // the glow stays behind the attractor
}
#else
background { rgb IFS_Lin(<0.16, 0.17, 0.19>) }
// The wall's pool of light, about the origin (scaled to the frame below).
#declare Pts_WallPigment = pigment {
  function { min(x * x + y * y, 1) }
  color_map {
    [0.00 rgb IFS_Lin(<0.47, 0.48, 0.51>)]
    [0.35 rgb IFS_Lin(<0.40, 0.41, 0.44>)]
    [0.70 rgb IFS_Lin(<0.30, 0.31, 0.34>)]
    [1.00 rgb IFS_Lin(<0.22, 0.23, 0.25>)]
  }
}
#if (IFS_Turning)
// A 3-D attractor or an orbiting camera: the wall stands behind everything
// the camera can see of the bounds at any turn and turns with the camera, so
// it stays behind the attractor; a floor of the same slate under the bounds
// catches the key light's shadow.
#ifdef (CameraOrbit)
  #declare Pts_WallBack = IFS_Reach + 0.05 * IFS_Extent;
#else
  #declare Pts_WallBack = IFS_Size.z / 2 + 0.05 * IFS_Extent;
#end
#declare Pts_Half = (Pts_WallBack + Pts_D) * tan(radians(IFS_VFov / 2));
plane {
  -z, -Pts_WallBack
  pigment {
    Pts_WallPigment
    scale <1.15 * IFS_Aspect, 1.25, 1> * Pts_Half
    translate <0, 0.20 * Pts_Half, 0>
  }
  finish { ambient 0.35 diffuse 0.65 specular 0 }
  no_reflection
  rotate -y * CameraAngle
  translate IFS_Center
}
#if (IFS_Solid)
plane {
  y, IFS_Lo.y - 0.01 * IFS_Extent
  pigment { rgb IFS_Lin(<0.40, 0.41, 0.44>) }
  finish { ambient 0.30 diffuse 0.70 specular 0 }
  no_reflection
}
#end
#else
// A slate wall a little behind the bounds, facing the camera, with a soft
// pool of light around the attractor that darkens towards the corners.
#if (Dimension = 2)
  #declare Pts_WallZ = 0.05 * IFS_Extent;            // 2-D data lie at z = 0
#else
  #declare Pts_WallZ = IFS_Hi.z + 0.05 * IFS_Extent;
#end
// Half the visible height of the wall (the pool of light follows the frame).
#declare Pts_Half = (Pts_WallZ - Pts_CamLoc.z) * tan(radians(IFS_VFov / 2));
plane {
  -z, -Pts_WallZ
  pigment {
    Pts_WallPigment
    scale <1.15 * IFS_Aspect, 1.25, 1> * Pts_Half
    translate <IFS_Center.x, IFS_Center.y + 0.20 * Pts_Half, 0>
  }
  finish { ambient 0.35 diffuse 0.65 specular 0 }
  no_reflection
}
#end
#end

// -------------------------------------------------------------- lights ---
// Key: upper left, in front.  The optional area light has no "jitter"
// keyword: fixed sample positions, so frames are repeatable.
#declare Pts_KeyDir = vnormalize(<-0.55, 0.75, -0.90>);
// PointsShadow: 0 none, 1 hard (default), 2 soft.  The soft shadow uses a
// 2 x 2 area light (nearly as soft as a larger grid for a cloud of points)
// but costs about 0.4 s more per 480 x 270 frame with 30k spheres, and
// 0.7 s more with adaptive antialiasing (+AM2 +R3); hard shadows keep a
// frame near 1 s, which a 96-frame movie on two cores needs.
#ifndef (PointsShadow) #declare PointsShadow = 1; #end
light_source {
  IFS_Center + Pts_D * IFS_Turned(Pts_KeyDir)
  color rgb <1.00, 0.96, 0.90> * 1.25
  #if (PointsShadow = 0)
    shadowless
  #end
  #if (PointsShadow >= 2)
    area_light 0.10 * Pts_D * x, 0.10 * Pts_D * y, 2, 2
    adaptive 0
    circular
    orient
  #end
}
// Fill: lower right, cooler and weaker, no shadows.
light_source {
  IFS_Center + Pts_D * IFS_Turned(<0.80, -0.25, -0.70>)
  color rgb <0.70, 0.78, 0.95> * 0.35
  shadowless
}

// ---------------------------------------------------------- attractor ---
#ifndef (PointRadius) #declare PointRadius = 0.004 * IFS_Extent; #end
#ifndef (PointsMinPixels) #declare PointsMinPixels = 0.55; #end
#declare PointRadius = IFS_VisibleRadius(PointRadius, PointsMargin, PointsMinPixels);
#include DataFile

#ifndef (MapCount) #declare MapCount = dimension_size(PieceSize, 1); #end

#declare Pts_Finish = finish {
  ambient 0.10
  diffuse 0.80
  specular 0.12
  roughness 0.06
}

#declare Pts_K = 0;
#while (Pts_K < min(MapCount, dimension_size(PieceSize, 1)))
  #if (PieceSize[Pts_K] > 0)
    object {
      Piece[Pts_K]
      texture {
        pigment { color rgb IFS_PieceColor(Pts_K, MapCount) }
        finish { Pts_Finish }
      }
    }
  #end
  #declare Pts_K = Pts_K + 1;
#end
