MODULE TcpPoses
  ! synthetic: flange poses (tool0) touching one point
  CONST robtarget pTcp1:=[[818.784,-150.795,640.462],[0.0000000,1.0000000,0.0000000,0.0000000],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
  CONST robtarget pTcp2:=[[862.298,-36.364,602.085],[0.2685358,0.9437144,0.1276794,-0.1448781],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
  CONST robtarget pTcp3:=[[742.033,-255.937,594.343],[0.2526840,-0.9430295,-0.0560187,-0.2090646],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
  CONST robtarget pTcp4:=[[806.442,-101.931,634.508],[0.1186039,0.8556489,0.5027804,-0.0317798],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
  CONST robtarget pTcp5:=[[743.134,-144.358,625.892],[0.0625940,-0.8980671,0.3999772,-0.1719757],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
  CONST robtarget pTcp6:=[[697.695,-138.349,600.952],[0.0960463,0.9304704,0.2027899,0.2896140],[0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
  PROC teach()
    MoveL pTcp1, v50, fine, tool0;
    MoveL pTcp2, v50, fine, tool0;
    MoveL pTcp3, v50, fine, tool0;
    MoveL pTcp4, v50, fine, tool0;
    MoveL pTcp5, v50, fine, tool0;
    MoveL pTcp6, v50, fine, tool0;
  ENDPROC
ENDMODULE
